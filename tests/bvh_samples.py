"""A small hand-written BVH file and helpers to make variants of it."""

BASE = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 5 0
\t\tCHANNELS 3 Zrotation Yrotation Xrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 3 0
\t\t}
\t}
\tJOINT LeftLeg
\t{
\t\tOFFSET 2 -1 0
\t\tCHANNELS 3 Xrotation Yrotation Zrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -4 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.0083333
1 2 3 10 20 30 0 0 0 5 5 5
-1 2.5 3 -10 20 90 1 2 3 0 0 0
"""

BASE_ROWS = [[1, 2, 3, 10, 20, 30, 0, 0, 0, 5, 5, 5], [-1, 2.5, 3, -10, 20, 90, 1, 2, 3, 0, 0, 0]]


def where(text, needle, nth=0):
    """1-based (line, column) of the ``nth`` occurrence of ``needle`` in ``text`` (LF only)."""
    pos = -1
    for _ in range(nth + 1):
        pos = text.index(needle, pos + 1)
    line = text.count("\n", 0, pos) + 1
    col = pos - (text.rfind("\n", 0, pos) + 1) + 1
    return line, col


def with_rows(text, rows):
    """``text`` with its frame rows replaced by ``rows`` (lists of values or strings)."""
    import re

    header = text[: text.index("\n", text.index("Frame Time")) + 1]
    header = re.sub(r"Frames: \d+", f"Frames: {len(rows)}", header)
    return header + "".join(" ".join(map(str, r)) + "\n" for r in rows)
