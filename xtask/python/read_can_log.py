"""Reads an fmc CAN log with python-can's candump reader (not fmc's code) and checks it
against the file's own lines: every line a frame, standard identifiers, at most 8 data
bytes, times that do not go back, the channel named. Prints a JSON summary.

Usage: python read_can_log.py FILE.log
"""

import json
import sys

import can


def main(path):
    with open(path) as f:
        lines = [l for l in f if l.strip()]
    frames = list(can.CanutilsLogReader(path))
    problems = []
    if len(frames) != len(lines):
        problems.append(f"{len(lines)} lines but python-can read {len(frames)} frames")
    if not frames:
        problems.append("no frames")
    last = 0.0
    for m in frames:
        if m.is_extended_id or m.arbitration_id > 0x7FF:
            problems.append(f"identifier {m.arbitration_id:#x} is not a standard one")
        if len(m.data) > 8:
            problems.append(f"{len(m.data)} data bytes")
        if m.timestamp < last:
            problems.append("time goes back")
        last = m.timestamp
    channels = sorted({str(m.channel) for m in frames})
    ids = sorted({m.arbitration_id for m in frames})
    print(json.dumps({"frames": len(frames), "channels": channels, "ids": [hex(i) for i in ids[:8]], "problems": problems}))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
