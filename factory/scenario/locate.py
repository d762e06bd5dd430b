"""Line numbers of the keys of a TOML document.

``tomllib`` gives values, not positions. :func:`locate` scans a document that
``tomllib`` has accepted and returns the line of every key, table header and
array element, keyed by the path of the value: a tuple of keys and array
indices such as ``("stations", 1, "failures", "ttf", "mean")``.

>>> pos = locate('[scenario]\\nname = "x"\\n[[stations]]\\nname = "m1"\\nprocess = { dist = "fixed", value = 5 }\\n')
>>> pos[("scenario", "name")], pos[("stations", 0)], pos[("stations", 0, "process", "value")]
(2, 3, 5)
"""

from __future__ import annotations

import bisect
import json

__all__ = ["Path", "locate", "nearest_line"]

Path = tuple[str | int, ...]

_BARE = set("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")


class _Scanner:
    def __init__(self, text: str) -> None:
        self.text = text
        self.n = len(text)
        self.i = 0
        self.starts = [0]
        for k, ch in enumerate(text):
            if ch == "\n":
                self.starts.append(k + 1)
        self.pos: dict[Path, int] = {}
        self.aot: dict[Path, int] = {}  # concrete array-of-tables path -> element count

    def line(self, i: int | None = None) -> int:
        return bisect.bisect_right(self.starts, self.i if i is None else i)

    def peek(self, k: int = 0) -> str:
        j = self.i + k
        return self.text[j] if j < self.n else ""

    def skip_ws(self, newlines: bool = False) -> None:
        while self.i < self.n:
            ch = self.text[self.i]
            if ch in " \t\r" or (newlines and ch == "\n"):
                self.i += 1
            elif ch == "#":
                while self.i < self.n and self.text[self.i] != "\n":
                    self.i += 1
            else:
                return

    def record(self, path: Path, line: int) -> None:
        self.pos.setdefault(path, line)

    # -- keys ----------------------------------------------------------------
    def key(self) -> list[str]:
        parts = []
        while True:
            self.skip_ws()
            ch = self.peek()
            if ch == '"':
                parts.append(self.basic_string())
            elif ch == "'":
                parts.append(self.literal_string())
            else:
                start = self.i
                while self.i < self.n and self.text[self.i] in _BARE:
                    self.i += 1
                parts.append(self.text[start : self.i])
            self.skip_ws()
            if self.peek() == ".":
                self.i += 1
                continue
            return parts

    # -- strings -------------------------------------------------------------
    def basic_string(self) -> str:
        if self.text.startswith('"""', self.i):
            end = self.i + 3
            while True:
                end = self.text.find('"""', end)
                if end < 0:
                    end = self.n
                    break
                # a backslash-escaped quote does not close; count preceding backslashes
                k, bs = end - 1, 0
                while k >= 0 and self.text[k] == "\\":
                    bs += 1
                    k -= 1
                if bs % 2 == 0:
                    break
                end += 1
            while end + 3 < self.n + 0 and self.text[end + 3 : end + 4] == '"':
                end += 1  # up to two extra quotes belong to the content
            value = self.text[self.i + 3 : end]
            self.i = end + 3
            return value
        self.i += 1
        out = []
        while self.i < self.n:
            ch = self.text[self.i]
            if ch == "\\":
                out.append(self.text[self.i : self.i + 2])
                self.i += 2
                continue
            if ch == '"':
                self.i += 1
                break
            out.append(ch)
            self.i += 1
        raw = "".join(out)
        try:
            return str(json.loads('"' + raw + '"'))
        except ValueError:
            return raw

    def literal_string(self) -> str:
        if self.text.startswith("'''", self.i):
            end = self.text.find("'''", self.i + 3)
            end = self.n if end < 0 else end
            while self.text[end + 3 : end + 4] == "'":
                end += 1
            value = self.text[self.i + 3 : end]
            self.i = end + 3
            return value
        end = self.text.find("'", self.i + 1)
        end = self.n if end < 0 else end
        value = self.text[self.i + 1 : end]
        self.i = end + 1
        return value

    # -- values --------------------------------------------------------------
    def value(self, path: Path) -> None:
        self.skip_ws()
        ch = self.peek()
        if ch == '"':
            self.basic_string()
        elif ch == "'":
            self.literal_string()
        elif ch == "[":
            self.array(path)
        elif ch == "{":
            self.inline_table(path)
        else:
            while self.i < self.n and self.text[self.i] not in ",]}\n#":
                self.i += 1

    def array(self, path: Path) -> None:
        self.i += 1
        idx = 0
        while True:
            self.skip_ws(newlines=True)
            if self.peek() == "]" or self.i >= self.n:
                self.i += 1
                return
            self.record((*path, idx), self.line())
            self.value((*path, idx))
            idx += 1
            self.skip_ws(newlines=True)
            if self.peek() == ",":
                self.i += 1

    def inline_table(self, path: Path) -> None:
        self.i += 1
        while True:
            self.skip_ws(newlines=True)
            if self.peek() == "}" or self.i >= self.n:
                self.i += 1
                return
            self.keyval(path)
            self.skip_ws(newlines=True)
            if self.peek() == ",":
                self.i += 1

    def keyval(self, table: Path) -> None:
        line = self.line()
        parts = self.key()
        for k in range(1, len(parts) + 1):
            self.record((*table, *parts[:k]), line)
        self.skip_ws()
        if self.peek() == "=":
            self.i += 1
        self.value((*table, *parts))

    # -- document ------------------------------------------------------------
    def resolve(self, parts: list[str], new_element: bool) -> Path:
        path: list[str | int] = []
        for k, part in enumerate(parts):
            path.append(part)
            last = k == len(parts) - 1
            concrete = tuple(path)
            if last and new_element:
                count = self.aot.get(concrete, 0)
                self.aot[concrete] = count + 1
                path.append(count)
            elif concrete in self.aot:
                path.append(self.aot[concrete] - 1)
        return tuple(path)

    def document(self) -> dict[Path, int]:
        table: Path = ()
        while self.i < self.n:
            self.skip_ws(newlines=True)
            if self.i >= self.n:
                break
            if self.peek() == "[":
                line = self.line()
                aot = self.peek(1) == "["
                self.i += 2 if aot else 1
                parts = self.key()
                self.skip_ws()
                self.i += 2 if aot else 1
                table = self.resolve(parts, aot)
                for k in range(1, len(table) + 1):
                    self.record(table[:k], line)
                self.pos[table] = line
            else:
                self.keyval(table)
            # rest of the line (comments)
            self.skip_ws()
            if self.peek() == "\n":
                self.i += 1
        return self.pos


def locate(text: str) -> dict[Path, int]:
    """Line (1-based) of every key, header and array element of a valid TOML ``text``."""
    return _Scanner(text).document()


def nearest_line(positions: dict[Path, int], path: Path) -> int:
    """The line of ``path``, else of its nearest recorded ancestor, else 1."""
    p = tuple(path)
    while p:
        if p in positions:
            return positions[p]
        p = p[:-1]
    return 1
