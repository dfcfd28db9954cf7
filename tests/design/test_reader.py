"""The IFC read path refuses what it cannot read, with the file named."""

from __future__ import annotations

import pytest

from splatscan.design.mapping import default_rules
from splatscan.design.reader import read_design
from splatscan.errors import FormatError, InputError


def _read(path, max_bytes=10_000_000):
    return read_design(path, default_rules(), ["door"], max_bytes=max_bytes)


def test_a_file_over_the_limit_is_refused_before_parsing(tmp_path):
    p = tmp_path / "big.ifc"
    p.write_bytes(b"ISO-10303-21;\n" + b" " * 5000)
    with pytest.raises(InputError, match="over the limit"):
        _read(p, max_bytes=1000)


@pytest.mark.parametrize("content, words", [
    (b"PK\x03\x04zipped", "ifcZIP"),
    (b"<?xml version='1.0'?><ifcXML/>", "ISO-10303-21"),
    (b"ISO-10303-21;\nHEADER;\nFILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n#1=IFCWALL(;\n", "could not be parsed"),
])
def test_a_malformed_file_is_a_format_error(tmp_path, content, words):
    p = tmp_path / "bad.ifc"
    p.write_bytes(content)
    with pytest.raises(FormatError, match=words) as err:
        _read(p)
    assert err.value.path == str(p)


def test_a_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="not found"):
        _read(tmp_path / "none.ifc")
