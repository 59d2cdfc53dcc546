"""A small JSON5 reader (stdlib has none), used only to see which keys a user's zenoh config
file sets explicitly. zenoh itself parses the file for real; this only has to agree with it on
structure. Supports comments, unquoted keys, single/double-quoted strings, trailing commas,
hex numbers, leading/trailing decimal points, +/- signs, Infinity and NaN.
"""
from __future__ import annotations

import math
import re
from typing import Any

_WS = re.compile(r"(?:\s|//[^\n]*(?:\n|$)|/\*.*?\*/)*", re.S)
_IDENT = re.compile(r"[A-Za-z_$][A-Za-z0-9_$]*")
_NUMBER = re.compile(
    r"[+-]?(?:0[xX][0-9a-fA-F]+|Infinity|NaN|(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)"
)
_ESCAPES = {"b": "\b", "f": "\f", "n": "\n", "r": "\r", "t": "\t", "v": "\v", "0": "\0",
            "\n": "", "'": "'", '"': '"', "\\": "\\", "/": "/"}


class _Parser:
    def __init__(self, text: str):
        self.s = text
        self.i = 0

    def error(self, what: str) -> ValueError:
        line = self.s.count("\n", 0, self.i) + 1
        return ValueError(f"JSON5: {what} at line {line}")

    def ws(self) -> None:
        self.i = _WS.match(self.s, self.i).end()

    def peek(self) -> str:
        return self.s[self.i] if self.i < len(self.s) else ""

    def value(self) -> Any:
        self.ws()
        c = self.peek()
        if c == "{":
            return self.obj()
        if c == "[":
            return self.arr()
        if c in "\"'":
            return self.string()
        m = _NUMBER.match(self.s, self.i)
        if m:
            self.i = m.end()
            return self.number(m.group())
        m = _IDENT.match(self.s, self.i)
        if m:
            word = m.group()
            self.i = m.end()
            if word == "true":
                return True
            if word == "false":
                return False
            if word == "null":
                return None
            raise self.error(f"unexpected word {word!r}")
        raise self.error(f"unexpected {c!r}" if c else "unexpected end")

    @staticmethod
    def number(tok: str) -> float | int:
        sign = -1 if tok.startswith("-") else 1
        body = tok.lstrip("+-")
        if body == "Infinity":
            return sign * math.inf
        if body == "NaN":
            return math.nan
        if body[:2] in ("0x", "0X"):
            return sign * int(body, 16)
        if re.fullmatch(r"\d+", body):
            return sign * int(body)
        return sign * float(body)

    def string(self) -> str:
        q = self.s[self.i]
        self.i += 1
        out = []
        while True:
            if self.i >= len(self.s):
                raise self.error("unterminated string")
            c = self.s[self.i]
            self.i += 1
            if c == q:
                return "".join(out)
            if c == "\\":
                e = self.s[self.i: self.i + 1]
                self.i += 1
                if e == "u":
                    out.append(chr(int(self.s[self.i: self.i + 4], 16)))
                    self.i += 4
                elif e == "x":
                    out.append(chr(int(self.s[self.i: self.i + 2], 16)))
                    self.i += 2
                else:
                    out.append(_ESCAPES.get(e, e))
            else:
                out.append(c)

    def key(self) -> str:
        self.ws()
        c = self.peek()
        if c in "\"'":
            return self.string()
        m = _IDENT.match(self.s, self.i)
        if not m:
            raise self.error("expected a key")
        self.i = m.end()
        return m.group()

    def obj(self) -> dict:
        self.i += 1
        out: dict = {}
        while True:
            self.ws()
            if self.peek() == "}":
                self.i += 1
                return out
            k = self.key()
            self.ws()
            if self.peek() != ":":
                raise self.error("expected ':'")
            self.i += 1
            out[k] = self.value()
            self.ws()
            c = self.peek()
            if c == ",":
                self.i += 1
            elif c == "}":
                self.i += 1
                return out
            else:
                raise self.error("expected ',' or '}'")

    def arr(self) -> list:
        self.i += 1
        out: list = []
        while True:
            self.ws()
            if self.peek() == "]":
                self.i += 1
                return out
            out.append(self.value())
            self.ws()
            c = self.peek()
            if c == ",":
                self.i += 1
            elif c == "]":
                self.i += 1
                return out
            else:
                raise self.error("expected ',' or ']'")


def loads(text: str) -> Any:
    p = _Parser(text)
    v = p.value()
    p.ws()
    if p.i != len(p.s):
        raise p.error("trailing characters")
    return v


def has_path(tree: Any, path: str) -> bool:
    """True if ``tree`` (nested dicts) has the slash-separated ``path``, e.g.
    ``"scouting/multicast/enabled"``."""
    node = tree
    for part in path.split("/"):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


__all__ = ["loads", "has_path"]
