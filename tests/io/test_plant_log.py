"""Tests of valvelib.io.plant_log: the streamed log reader, its number parser, the writer."""

import math

import numpy as np
import pytest

from valvelib.io.plant_log import (
    LogFormatError,
    code_table,
    format_rows,
    iter_log_blocks,
    parse_number,
    read_log_header,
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
