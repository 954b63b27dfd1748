"""Rows as text: the markdown table and the CSV writer."""

import csv
import io

import pytest

from baselines.experiments.formats import csv_text, markdown


def test_markdown_table_layout_and_alignment():
    text = markdown(["a", "b", "c"], [["1", "2", "3"]], align="lr")
    assert text == "| a | b | c |\n|---|---:|---|\n| 1 | 2 | 3 |\n"


def test_csv_text_writes_none_empty_and_keeps_the_line_ends_asked_for():
    rows = [{"a": 1, "b": None}, {"a": 2.5, "b": "x,y"}]
    text = csv_text(rows, ["a", "b"])
    assert text == 'a,b\r\n1,\r\n2.5,"x,y"\r\n'
    assert csv_text(rows, ["a", "b"], lineterminator="\n") == text.replace("\r\n", "\n")
    assert list(csv.DictReader(io.StringIO(text))) == [
        {"a": "1", "b": ""},
        {"a": "2.5", "b": "x,y"},
    ]


def test_csv_text_refuses_or_drops_keys_outside_the_header():
    with pytest.raises(ValueError):
        csv_text([{"a": 1, "extra": 2}], ["a"])
    assert csv_text([{"a": 1, "extra": 2}], ["a"], extrasaction="ignore") == "a\r\n1\r\n"
