"""A head's turn followed over frames: a target's yaw kept on one side as it passes behind the
body, the swing across when it comes back on the other side spread into a minimum-jerk blend,
and the whole turn kept within a pace."""

import math

from .jit import kernel


@kernel
def follow_yaw(out, crossed, yaw, right, left):
    """out: (N,) a target's yaw ``yaw`` (N,) (radians in [-pi, pi], left positive) followed
    continuously: as it is at frame 0 and wherever ``-right <= yaw <= left`` (the neck faces it
    the shorter way), elsewhere the previous frame's value turned by the shorter change (a
    target passing behind the body stays on the side it was, beyond pi, until it comes within
    reach on the other side).
    crossed: (N,) bool out, the frames where it comes back so, ``out`` jumping by 2 pi."""
    for f in range(yaw.shape[0]):
        crossed[f] = False
        if f == 0:
            out[f] = yaw[f]
            continue
        d = yaw[f] - yaw[f - 1]
        d -= 2.0 * math.pi * math.floor((d + math.pi) / (2.0 * math.pi))
        out[f] = out[f - 1] + d
        if -right <= yaw[f] <= left and abs(out[f] - yaw[f]) > math.pi:
            out[f] = yaw[f]
            crossed[f] = True


@kernel
def ease_jumps(out, track, jumps, step):
    """out: (N,) ``track`` (N,) with its change at each of the ``jumps`` (N,) bool frames spread
    into a minimum-jerk blend from the value before it to the track, over 1.875 x the change /
    ``step`` frames (its peak speed about ``step`` a frame; between the two, never beyond either);
    a jump during a blend starts a new one from where that had got to."""
    held, frames, t = 0.0, 0.0, 0.0  # the value blended from, the blend's length, frames into it
    for f in range(track.shape[0]):
        if f > 0 and jumps[f]:
            held = out[f - 1]
            frames, t = 1.875 * abs(track[f] - held) / step, 0.0
        if t < frames:
            s = t / frames
            out[f] = held + s * s * s * (10.0 - s * (15.0 - 6.0 * s)) * (track[f] - held)
            t += 1.0
        else:
            out[f] = track[f]


@kernel
def pace(out, track, moves, steps):
    """out: (N, K) ``track`` (N, K), a turn away from a moving base and back (0 before and after
    its frames), kept so that base and turn together change by at most ``steps`` (N + 1,) (the
    norm of the change into each frame, and out of the last), the base changing by ``moves``
    (N + 1, K) there: followed forwards as fast as that lets it, then backwards so that it is
    back at 0 by the end (twice over, each pass shortening only the steps the other left too long)."""
    n, k = track.shape
    for f in range(n):
        for i in range(k):
            out[f, i] = track[f, i]
    for _ in range(2):
        for backwards in (False, True):
            for g in range(n):
                f = n - 1 - g if backwards else g
                near, at = (f + 1, f + 1) if backwards else (f - 1, f)  # the frame next to it, the step between them
                sign = -1.0 if backwards else 1.0  # (the step's direction: from near to f)
                norm = 0.0
                for i in range(k):
                    d = out[f, i] - (out[near, i] if 0 <= near < n else 0.0) + sign * moves[at, i]
                    norm += d * d
                norm = math.sqrt(norm)
                if norm > steps[at]:
                    for i in range(k):
                        base = (out[near, i] if 0 <= near < n else 0.0) - sign * moves[at, i]
                        out[f, i] = base + (out[f, i] - base) * steps[at] / norm
