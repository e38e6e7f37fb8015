"""Generated sections of the benchmark READMEs, and the check that no figure lives outside them.

A generated section is the text between ``<!-- bench:NAME:begin -->`` and
``<!-- bench:NAME:end -->`` (on their own lines, or both on one line for an inline figure).
:func:`replace` puts a new body there.  :func:`stray_figures` lists every measured-looking
figure of a markdown text that is *not* inside such a section: a ratio (``3.1×``, ``100x``),
a duration (``20 min``, ``41 ms``, ``~30 s``), a percentage (``40 %``) or a decimal with two or
more fractional digits (``0.983``).  Not counted: code (fenced or indented blocks, inline
backticks), HTML comments, version numbers (``Python 3.13``) and thresholds, i.e. numbers right
after ``≥ ≤ >= <= < >`` (a target is a promise, not a measurement).
"""
from __future__ import annotations

import re

FIGURE = re.compile(
    r"~?(?<![\w.])\d[\d,]*(?:\.\d+)?(?:\s?(?:×|x\b)"      # ratios
    r"|\s?(?:ms|s|min|minutes|seconds|hours?)\b"           # durations
    r"|\s?%)"                                              # percentages
    r"|(?<![\w.])\d+\.\d{2,}\b")                           # metrics such as 0.983
THRESHOLD = re.compile(r"(?:≥|≤|>=|<=|<|>|±)\s*~?$")
#: a version number: ``Python 3.13``
VERSION = re.compile(r"(?:Python|GIMP|Krita|OpenCV|numpy|scipy|Linux|version)\s$")


def markers(name: str) -> tuple[str, str]:
    return f"<!-- bench:{name}:begin -->", f"<!-- bench:{name}:end -->"


SECTION = re.compile(r"<!-- bench:([\w-]+):begin -->(.*?)<!-- bench:\1:end -->", re.S)


def names(text: str) -> list[str]:
    """The generated sections of ``text``, in order (markers quoted in code do not count)."""
    return [m.group(1) for m in SECTION.finditer(_no_code(text))]


def replace(text: str, name: str, body: str, where: str = "the file") -> str:
    """``text`` with the section ``name``'s body replaced by ``body`` (inline when the markers share a line)."""
    begin, end = markers(name)
    if text.count(begin) != 1 or text.count(end) != 1 or text.index(begin) > text.index(end):
        raise SystemExit(f"{where}: needs exactly one {begin} ... {end} section")
    a, b = text.index(begin) + len(begin), text.index(end)
    inline = "\n" not in text[a:b]
    body = body.strip()
    if inline and "\n" in body:
        raise SystemExit(f"{where}: section {name} is inline, its body must be one line")
    return text[:a] + (body if inline else f"\n{body}\n") + text[b:]


def _blank(match: re.Match) -> str:
    """The match replaced by spaces (newlines kept, so line numbers stay)."""
    return re.sub(r"[^\n]", " ", match.group(0))


def _no_code(text: str) -> str:
    """``text`` with fenced and indented code blocks and inline code blanked out."""
    text = re.sub(r"^```.*?^```", _blank, text, flags=re.S | re.M)
    lines = text.split("\n")
    for i, line in enumerate(lines):  # indented code: 4 spaces after a blank or another code line
        if line.startswith("    ") and (i == 0 or not lines[i - 1].strip() or lines[i - 1].startswith("    ")):
            lines[i] = " " * len(line)
    return re.sub(r"`[^`\n]*`", _blank, "\n".join(lines))


def prose(text: str) -> str:
    """``text`` with code, generated sections and comments blanked out (same lines and columns)."""
    text = SECTION.sub(_blank, _no_code(text))
    return re.sub(r"<!--.*?-->", _blank, text, flags=re.S)


def stray_figures(text: str) -> list[tuple[int, str]]:
    """(line number, figure) of every figure outside the generated sections (see the module docstring)."""
    clean = prose(text)
    out = []
    for m in FIGURE.finditer(clean):
        before = clean[max(0, m.start() - 10):m.start()]
        if THRESHOLD.search(before) or VERSION.search(before):
            continue
        out.append((clean.count("\n", 0, m.start()) + 1, m.group(0).strip()))
    return out
