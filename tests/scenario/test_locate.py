"""The TOML locator finds the line of every key, against documents whose lines are known."""

from __future__ import annotations

import tomllib
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from factory.scenario.locate import Path, locate, nearest_line

KEYS = st.sampled_from(["name", "to", "mean", "process", "a-b", "x_1", "quoted key", "ttf", "dist"])
SCALARS = st.one_of(
    st.integers(-5, 5),
    st.floats(allow_nan=False, allow_infinity=False, width=32),
    st.booleans(),
    st.text(alphabet="ab #=[]{}\"'x", max_size=6),
)


def _key(k: str) -> str:
    return k if k.replace("-", "").replace("_", "").isalnum() else '"' + k + '"'


def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return repr(v)


class Writer:
    """Writes TOML and remembers the line of every path it writes."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.expected: dict[Path, int] = {}

    def mark(self, path: Path) -> None:
        self.expected.setdefault(path, len(self.lines) + 1)

    def inline(self, path: Path, value: Any) -> str:
        if isinstance(value, dict):
            parts = []
            for k, v in value.items():
                self.mark((*path, k))
                parts.append(f"{_key(k)} = {self.inline((*path, k), v)}")
            return "{ " + ", ".join(parts) + " }"
        if isinstance(value, list):
            out = []
            for i, v in enumerate(value):
                self.mark((*path, i))
                out.append(self.inline((*path, i), v))
            return "[" + ", ".join(out) + "]"
        return _scalar(value)

    def table(self, path: Path, table: dict[str, Any]) -> None:
        for k, v in table.items():
            if isinstance(v, list) and v and all(isinstance(x, dict) for x in v) and len(path) < 2:
                continue  # written below as arrays of tables
            self.mark((*path, k))
            self.lines.append(f"{_key(k)} = {self.inline((*path, k), v)}  # c")
        for k, v in table.items():
            if isinstance(v, list) and v and all(isinstance(x, dict) for x in v) and len(path) < 2:
                for i, item in enumerate(v):
                    self.lines.append("")
                    self.mark((*path, k, i))
                    self.expected[(*path, k, i)] = len(self.lines) + 1
                    self.lines.append("[[" + ".".join(_key(str(p)) for p in (*path, k) if isinstance(p, str)) + "]]")
                    self.table((*path, k, i), item)


inline_values = st.recursive(
    SCALARS,
    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(KEYS, inner, max_size=3)),
    max_leaves=6,
)
tables = st.dictionaries(KEYS, inline_values, max_size=4)
documents = st.dictionaries(
    st.sampled_from(["scenario", "results", "x"]),
    tables,
    max_size=2,
).flatmap(
    lambda top: st.lists(tables, max_size=3).map(lambda stations: {**top, "stations": stations} if stations else top)
)


@settings(max_examples=150, deadline=None)
@given(documents)
def test_every_written_key_is_located_on_its_line(doc: dict[str, Any]) -> None:
    w = Writer()
    for name, value in doc.items():
        if name == "stations":
            continue
        w.mark((name,))
        w.lines.append(f"[{name}]")
        w.table((name,), value)
    if "stations" in doc:
        w.table((), {"stations": doc["stations"]})
    text = "\n".join(w.lines) + "\n"
    assert tomllib.loads(text) == doc
    found = locate(text)
    for path, line in w.expected.items():
        assert found.get(path) == line, (path, line, found.get(path), text)


def test_nearest_line_falls_back_to_the_table() -> None:
    pos = locate('[scenario]\nname = "x"\n\n[[stations]]\nname = "m1"\n')
    assert nearest_line(pos, ("stations", 0, "process", "mean")) == 4
    assert nearest_line(pos, ("nothing",)) == 1


def test_multiline_strings_and_arrays() -> None:
    text = "a = \"\"\"\nb = 1\n\"\"\"\nc = [\n  1,\n  { d = 2 },\n]\n[t]\ne = '''x\n[not]'''\nf = 3\n"
    tomllib.loads(text)
    pos = locate(text)
    assert pos[("a",)] == 1 and ("b",) not in pos
    assert pos[("c",)] == 4 and pos[("c", 0)] == 5 and pos[("c", 1, "d")] == 6
    assert pos[("t", "e")] == 9 and pos[("t", "f")] == 11 and ("not",) not in pos
