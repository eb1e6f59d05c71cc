"""Tests of valvelib.io.plant_log: the streamed log reader, its number parser, the writer."""

import math

import numpy as np
import pytest

from valvelib.io.plant_log import (
    SLOT_DP,
    SLOT_P1,
    SLOT_P2,
    SLOT_TIME,
    TIME_LOCAL,
    TIME_SECONDS,
    TIME_UTC,
    LogFormatError,
    code_table,
    format_rows,
    iter_log_blocks,
    parse_number,
    parse_timestamp,
    read_log_header,
    read_log_span,
    read_plant_log,
)


def _write(tmp_path, text, name="log.csv"):
    path = tmp_path / name
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return path


@pytest.mark.parametrize("text, match", [
    ("", r"log\.csv: no header line"),
    ("# comment\n\n  \n", r"log\.csv: no header line"),
    ("time_s,opening_pct,p1_pa\n", r"log\.csv:1: missing column p2_pa \(a plant log needs "
                                   r"time_s, opening_pct, p1_pa, p2_pa"),
    ("# c\ntime,opening_pct,p1_pa,p2_pa\n", r"log\.csv:2: missing column time_s"),
    ("time_s,opening_pct,p1_pa,p2_pa,p1_pa\n", r"log\.csv:1: column p1_pa appears twice"),
    ("time_s,opening_pct,p1_pa,p2_pa,dp_pa\n", r"log\.csv:1: columns p2_pa and dp_pa both "
                                              r"give the pressure drop"),
    ("time_s,timestamp,opening_pct,dp_pa\n", r"log\.csv:1: columns time_s and timestamp "
                                            r"both give the time"),
    ("timestamp,opening_pct,p2_pa\n", r"log\.csv:1: missing column p1_pa .*or dp_pa in "
                                     r"place of p2_pa"),
])
def test_bad_header_names_file_and_line(tmp_path, text, match):
    with pytest.raises(LogFormatError, match=match):
        read_log_header(_write(tmp_path, text))


def test_missing_log_file(tmp_path):
    with pytest.raises(LogFormatError, match=r"nope\.csv: no such log file"):
        read_log_header(tmp_path / "nope.csv")


def test_header_maps_columns_to_slots_and_ignores_others(tmp_path):
    h = read_log_header(_write(tmp_path, '\ufeff# x\n"p2_pa", tag ,time_s,p1_pa,opening_pct,'
                                         "temperature_c\n"))
    assert h.slots.tolist() == [3, -1, 0, 2, 1, 4]
    assert h.has_temperature and h.line == 2


def test_samples_keep_their_lines_and_skip_comments_and_blanks(tmp_path):
    text = ("time_s,opening_pct,p1_pa,p2_pa\n0,50,2e5,1.8e5\n# note\n\n"
            "1,  51 ,\"200100\",180000\r\n2,52,2e5\n3,x,,1\n4,5,6,7,8\n5,1,2,3")
    log = read_plant_log(_write(tmp_path, text))
    assert log["line"].tolist() == [2, 5, 6, 7, 8, 9]
    np.testing.assert_array_equal(log["time_s"], [0, 1, 2, 3, 4, 5])
    np.testing.assert_array_equal(log["p1_pa"][:2], [2e5, 200100.0])
    assert log["malformed"].tolist() == [False, False, True, True, True, False]
    assert math.isnan(log["p2_pa"][2])  # the short line
    assert math.isnan(log["opening_pct"][3]) and math.isnan(log["p1_pa"][3])
    assert log["p2_pa"][5] == 3.0  # the last line needs no newline
    assert "temperature_c" not in log


@pytest.mark.parametrize("block_bytes", [1, 7, 64, 1000])
def test_blocks_of_any_size_give_the_same_samples(tmp_path, block_bytes):
    rng = np.random.default_rng(3)
    rows = [f"{i * 1e-3:.3f},{rng.uniform(0, 100):.4f},{rng.uniform(1e5, 3e5):.2f},"
            f"{rng.uniform(1e5, 2e5):.1f}" for i in range(300)]
    rows[17] = "# comment inside"
    rows[40] = "0.04,bad"
    path = _write(tmp_path, "time_s,opening_pct,p1_pa,p2_pa\n" + "\n".join(rows) + "\n")
    h = read_log_header(path)
    one = np.concatenate([b.values for b in iter_log_blocks(h)])
    many = list(iter_log_blocks(h, block_bytes=block_bytes))
    np.testing.assert_array_equal(np.concatenate([b.values for b in many]), one)
    assert np.concatenate([b.lines for b in many]).tolist() == \
        [i + 2 for i in range(300) if i != 17]


@pytest.mark.parametrize("block_bytes", [0, -1, 2.5, True])
def test_block_size_is_checked(tmp_path, block_bytes):
    h = read_log_header(_write(tmp_path, "time_s,opening_pct,p1_pa,p2_pa\n"))
    with pytest.raises(ValueError, match="block_bytes must be an integer >= 1"):
        list(iter_log_blocks(h, block_bytes=block_bytes))


@pytest.mark.parametrize("text", ["0", "-0.5", "+12", "1.", ".25", "1e5", "2.5E-3", "-7e+2",
                                  "123456.789", "0.000123", "250000.1", "1e22", "9e-23",
                                  "123456789012345", "0.1234567890123456789"])
def test_number_parser_agrees_with_float(text):
    assert parse_number(text) == pytest.approx(float(text), rel=2.3e-16, abs=0.0)


def test_number_parser_is_exact_to_15_digits_and_powers_within_22():
    rng = np.random.default_rng(0)
    values = rng.uniform(-1e6, 1e6, 20000) * 10.0 ** rng.integers(-6, 6, 20000)
    texts = ([f"{v:.15g}" for v in values] + [f"{v:.6f}" for v in values[:5000] / 1e6]
             + [f"{v:.3f}" for v in values[:5000]] + [f"{v:.7e}" for v in values[:5000]])
    assert [parse_number(t) for t in texts] == [float(t) for t in texts]


@pytest.mark.parametrize("text", ["", " ", "abc", "nan", "inf", "1e", "1.2.3", "--1", "1,5",
                                  "e5", ".", "0x10", "1e999"])
def test_number_parser_reads_anything_else_as_nan(text):
    assert math.isnan(parse_number(text))


def test_writer_copies_time_and_leaves_invalid_rows_empty(tmp_path):
    path = _write(tmp_path, "time_s,opening_pct,p1_pa,p2_pa\n 0.500 ,1,2,3\nabc,1,2,3\n")
    block = next(iter_log_blocks(read_log_header(path)))
    cols = np.array([[0.0236651234, 0.0, 1.5e-7], [1.0, 2.0, 3.0]])
    out = bytes(format_rows(block, cols, np.array([True, False]), np.array([1, 0]),
                            [b"", b"a;b"]))
    assert out == b"0.500,2.366512e-02,0,1.500000e-07,a;b\n,,,,\n"


@pytest.mark.parametrize("value", [1.0, 9.9999995, 0.1, 123456.75, 2.5e-12, 5e-324, 1.7e308,
                                   0.0123456789])
def test_writer_keeps_seven_significant_digits(tmp_path, value):
    path = _write(tmp_path, "time_s,opening_pct,p1_pa,p2_pa\n0,1,2,3\n")
    block = next(iter_log_blocks(read_log_header(path)))
    out = bytes(format_rows(block, np.array([[value]]), np.array([True]), np.array([0]),
                            [b""]))
    written = float(out.decode().split(",")[1])
    assert written == pytest.approx(value, rel=5.0000001e-7)


def test_code_table_refuses_commas():
    with pytest.raises(ValueError, match="commas or newlines"):
        code_table([b"a,b"])


def test_text_in_a_field_is_malformed_and_a_missing_value_is_not(tmp_path):
    text = ("time_s,opening_pct,p1_pa,p2_pa,temperature_c\n0,ERR,2e5,1e5,20\n"
            "1,50,,NaN,-inf\n2,50,2e5,abc,x\n3,50,1e999,1e5,20\n")
    blocks = list(iter_log_blocks(read_log_header(_write(tmp_path, text))))
    block = blocks[0]
    assert block.malformed.tolist() == [True, False, True, False]
    assert block.text_slots.tolist() == [1 << 1, 0, (1 << 3) | (1 << 4), 0]
    assert block.values[3, 2] == math.inf  # too large for a double: infinite, not text


@pytest.mark.parametrize("columns, pressures", [
    ("p1_pa,p2_pa", (SLOT_P1, SLOT_P2)),
    ("p1_pa,dp_pa", (SLOT_P1, SLOT_DP)),
    ("dp_pa", (SLOT_DP,)),
])
def test_pressure_drop_comes_from_two_gauges_or_one_transmitter(tmp_path, columns, pressures):
    h = read_log_header(_write(tmp_path, f"time_s,opening_pct,{columns}\n0,50,{columns}\n"))
    assert h.pressure_slots == pressures
    assert h.has_dp == (SLOT_DP in pressures) and h.has_p1 == (SLOT_P1 in pressures)


def test_a_dp_column_is_read_into_its_own_slot(tmp_path):
    log = read_plant_log(_write(tmp_path, "time_s,opening_pct,dp_pa\n0,50,2.5e4\n1,50,\n"))
    np.testing.assert_array_equal(log["dp_pa"][:1], [2.5e4])
    assert math.isnan(log["dp_pa"][1]) and not log["malformed"].any()
    assert "p1_pa" not in log and "p2_pa" not in log


@pytest.mark.parametrize("text, expected", [
    ("2024-03-01T12:00:00", (1709294400, 0, False)),
    ("2024-03-01 12:00", (1709294400, 0, False)),
    ("2024-03-01", (1709251200, 0, False)),
    ("2024-03-01T12:00:00Z", (1709294400, 0, True)),
    ("2024-03-01t12:00:00z", (1709294400, 0, True)),
    ("2024-03-01T14:00:00+02:00", (1709294400, 0, True)),
    ("2024-03-01T06:30:00-0530", (1709294400, 0, True)),
    ("2024-03-01T13:00:00+01", (1709294400, 0, True)),
    ("2024-03-01T12:00:00.125", (1709294400, 125000000, False)),
    ("2024-03-01T12:00:00.000000001Z", (1709294400, 1, True)),
    ("2024-03-01T12:00:00.1234567899", (1709294400, 123456789, False)),
    ("2024-02-29T00:00:00", (1709164800, 0, False)),
    ("1969-12-31T23:59:59.5Z", (-1, 500000000, True)),
])
def test_timestamp_parser_reads_iso_8601(text, expected):
    assert parse_timestamp(text) == expected


@pytest.mark.parametrize("text", ["2023-02-29", "2024-13-01", "2024-03-01T24:00:00",
                                  "2024-03-01T12:60", "2024-03-01T12", "2024-03-01T12:00:00.",
                                  "2024-03-01T12:00:00+2", "2024-03-01T12:00:00 UTC",
                                  "2024/03/01 12:00", "12.5", "", "yesterday"])
def test_timestamp_parser_refuses_anything_else(text):
    assert parse_timestamp(text) is None


def test_timestamps_become_seconds_from_the_first(tmp_path):
    text = ("timestamp,opening_pct,p1_pa,p2_pa\n2024-03-01T23:59:59.75+02:00,50,2e5,1e5\n"
            "2024-03-01T22:00:00.25Z,50,2e5,1e5\n2024-03-01 22:00:01Z,50,2e5,1e5\n")
    path = _write(tmp_path, text)
    h = read_log_header(path)
    assert h.timestamps and h.time_kind == TIME_UTC and h.time_name == "timestamp"
    block = next(iter_log_blocks(h))
    assert block.time_sec.tolist() == [0, 0, 1] and block.time_ns.tolist() == [0, 5e8, 25e7]
    np.testing.assert_array_equal(block.values[:, SLOT_TIME], [0.0, 0.5, 1.25])
    assert not block.malformed.any()


def test_the_first_readable_time_decides_the_kind_of_the_log(tmp_path):
    text = ("time_s,opening_pct,p1_pa,p2_pa\nERR,50,2e5,1e5\n2024-03-01T12:00:00,50,2e5,1e5\n"
            "2024-03-01T12:00:01Z,50,2e5,1e5\n12.5,50,2e5,1e5\n\n"
            "2024-03-01T12:00:02.5,50,2e5,1e5\n")
    path = _write(tmp_path, text)
    h = read_log_header(path)
    assert h.time_kind == TIME_LOCAL and h.timestamps
    block = next(iter_log_blocks(h))
    # text, then a timestamp with an offset and a number in a log of local timestamps
    assert block.malformed.tolist() == [True, False, True, True, False]
    assert block.text_slots.tolist() == [1 << SLOT_TIME, 0, 1 << SLOT_TIME, 1 << SLOT_TIME, 0]
    np.testing.assert_array_equal(block.values[[1, 4], SLOT_TIME], [0.0, 2.5])
    assert np.isnan(block.values[[0, 2, 3], SLOT_TIME]).all()


def test_a_timestamp_in_a_log_of_seconds_is_malformed(tmp_path):
    text = "time_s,opening_pct,p1_pa,p2_pa\n0.5,50,2e5,1e5\n2024-03-01T12:00:00,50,2e5,1e5\n"
    h = read_log_header(_write(tmp_path, text))
    assert h.time_kind == TIME_SECONDS and not h.timestamps
    block = next(iter_log_blocks(h))
    assert block.malformed.tolist() == [False, True]
    assert block.text_slots.tolist() == [0, 1 << SLOT_TIME]


def test_writer_keeps_the_timestamp_and_adds_exact_seconds(tmp_path):
    text = ("timestamp,opening_pct,p1_pa,p2_pa\n2024-03-01T12:00:00.1Z,1,2,3\n"
            "2024-03-01T12:00:00.35Z,1,2,3\n2024-03-01T12:01:40.100000001Z,1,2,3\nx,1,2,3\n")
    block = next(iter_log_blocks(read_log_header(_write(tmp_path, text))))
    out = bytes(format_rows(block, np.ones((4, 1)), np.array([True] * 3 + [False]),
                            np.zeros(4, dtype=int), [b""]))
    assert out.decode().splitlines() == ["2024-03-01T12:00:00.1Z,0,1.000000e+00,",
                                         "2024-03-01T12:00:00.35Z,0.25,1.000000e+00,",
                                         "2024-03-01T12:01:40.100000001Z,100.000000001,"
                                         "1.000000e+00,",
                                         ",,,"]


@pytest.mark.parametrize("block_bytes", [1, 17, 64, 1000])
def test_blocks_of_any_size_give_the_same_timestamps(tmp_path, block_bytes):
    rows = "".join(f"2024-03-01T12:{k // 60:02d}:{k % 60:02d}.{k:03d}+01:00,50,{k}\n"
                   for k in range(200))
    h = read_log_header(_write(tmp_path, "timestamp,opening_pct,dp_pa\n" + rows))
    blocks = list(iter_log_blocks(h, block_bytes=block_bytes))
    sec = np.concatenate([b.time_sec for b in blocks])
    ns = np.concatenate([b.time_ns for b in blocks])
    k = np.arange(200)
    assert sec.tolist() == k.tolist() and ns.tolist() == (k * 1_000_000).tolist()


def test_a_span_read_again_from_a_sample_starts_with_that_sample(tmp_path):
    rows = [f"{i * 1e-3:.3f},50,{2e5 + i:.1f},1e5" for i in range(50)]
    rows[10] = "# comment"
    path = _write(tmp_path, "time_s,opening_pct,p1_pa,p2_pa\n" + "\n".join(rows) + "\n")
    h = read_log_header(path)
    with open(path, "rb", buffering=0) as fh:
        first = read_log_span(h, fh, h.data_offset, h.line + 1, 300)
        assert not first.eof and 0 < len(first.block) < 49
        offset, line = first.resume(7)
        again = read_log_span(h, fh, offset, line, 1 << 20)
    assert again.eof
    np.testing.assert_array_equal(again.block.values, read_plant_log_values(path)[7:])
    assert again.block.lines[0] == first.block.lines[7] == 9
    assert first.resume(len(first.block)) == (first.end, first.end_line)


def read_plant_log_values(path):
    return np.concatenate([b.values for b in iter_log_blocks(read_log_header(path))])


def test_a_line_longer_than_the_block_is_read_whole(tmp_path):
    path = _write(tmp_path, "time_s,opening_pct,p1_pa,p2_pa,note\n"
                            f"0.0,50,2e5,1e5,{'x' * 500}\n" + "0.001,50,2e5,1e5,y\n" * 100)
    h = read_log_header(path)
    with open(path, "rb", buffering=0) as fh:
        span = read_log_span(h, fh, h.data_offset, h.line + 1, 16)
    assert not span.eof and span.block.lines[0] == 2
    np.testing.assert_array_equal(span.block.values[0, :4], [0.0, 50.0, 2e5, 1e5])
