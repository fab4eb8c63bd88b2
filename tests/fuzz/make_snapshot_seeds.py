#!/usr/bin/env python3
"""Writes the seed corpus of snapshot_fuzz (tests/fuzz/corpus/snapshot_fuzz/):
tracker snapshots in the layout of pipeline/association/tracker_snapshot.h,
valid ones and the faults the reader must refuse.
    tests/fuzz/make_snapshot_seeds.py tests/fuzz/corpus/snapshot_fuzz
"""
import struct
import sys
import zlib
from pathlib import Path


def s(text):
    b = text.encode()
    return struct.pack("<I", len(b)) + b


def floats(v):
    return struct.pack("<I", len(v)) + struct.pack(f"<{len(v)}f", *v)


def doubles(v):
    return struct.pack("<I", len(v)) + struct.pack(f"<{len(v)}d", *v)


def target(tid, state, frames, feature, public_id=0, extra=()):
    out = struct.pack("<iii", tid, public_id, state)
    out += struct.pack("<9i", frames[0], frames[-1], len(frames), 2, 0, frames[-1] - frames[0], frames[0], frames[-1], len(frames))
    out += struct.pack("<d", 0.8)
    out += struct.pack("<8d", 120.0, 200.0, 0.4, 180.0, 1.0, 0.0, 0.0, 0.0)
    cov = [1.0 if i % 9 == 0 else 0.0 for i in range(64)]
    out += struct.pack("<64d", *cov)
    out += struct.pack("<4d", 84.0, 110.0, 72.0, 180.0)
    out += floats(feature)
    out += doubles(list(extra))
    out += struct.pack("<I", len(frames))
    for f in frames:
        out += struct.pack("<i4dd", f, 80.0 + f, 110.0, 72.0, 180.0, 0.9) + floats(feature)
    return out


def snapshot(targets, next_id, last_frame, lifecycle="mdp", version=2, source="cam", next_public_id=1, final=0,
             extra=()):
    payload = s(source) + s(lifecycle) + s("mdp handcrafted histogram") + struct.pack("<qI", 1765680000000, final)
    payload += struct.pack("<iiiiq", next_id, next_public_id, 4, last_frame, 40)
    payload += doubles(list(extra))
    payload += struct.pack("<I", len(targets)) + b"".join(targets)
    return b"CTSNAP\r\n" + struct.pack("<III", version, len(payload), zlib.crc32(payload)) + payload


def main():
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    mdp_slot = [84.0, 110.0, 72.0, 180.0, 3, 2.5, 0, 1]
    two = snapshot([target(3, 2, [95, 97, 100], [0.5, -0.5], 2, mdp_slot), target(7, 1, [99, 100], [], 0, mdp_slot)],
                   9, 100, next_public_id=3, extra=[0, 99, 2, 0.9, 0.8, 0])
    seeds = {
        "two_targets.snapshot": two,
        "baseline_empty.snapshot": snapshot([], 1, 0, "baseline"),
        "truncated.snapshot": two[: len(two) - 10],
        "bit_flipped.snapshot": two[:40] + bytes([two[40] ^ 0x20]) + two[41:],
        "version_3.snapshot": snapshot([], 4, 10, version=3),
        "version_1.snapshot": snapshot([], 4, 10, version=1),
        "public_id_twice.snapshot": snapshot([target(3, 2, [10], [], 1), target(4, 2, [10], [], 1)], 9, 10,
                                             next_public_id=2),
        "final.snapshot": snapshot([target(2, 1, [7, 8], [0.25], 1, mdp_slot)], 3, 8, next_public_id=2, final=1),
        "id_above_next.snapshot": snapshot([target(9, 2, [10], [])], 9, 10),
        "foreign.json": b'{"next_id": 5, "targets": []}\n',
        "header_only.snapshot": b"CTSNAP\r\n\x01\x00\x00\x00",
    }
    for name, data in seeds.items():
        (out / name).write_bytes(data)


if __name__ == "__main__":
    main()
