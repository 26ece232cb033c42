#!/usr/bin/env python3
"""Print a time inside an MCAP file's message range as 'sec.nsec' (for Lichtblick's ?time= URL parameter).
Usage: mcap_time.py FILE.mcap [FRACTION]   (FRACTION of the way from first to last message; default 0.9)"""
import struct, sys
path = sys.argv[1]; frac = float(sys.argv[2]) if len(sys.argv) > 2 else 0.9
with open(path, "rb") as f:
    f.seek(-8 - 29, 2)
    foot = f.read(29)
    assert foot[0] == 0x02, "no footer"
    summary_start, = struct.unpack_from("<Q", foot, 9)
    assert summary_start, "no summary section"
    f.seek(summary_start)
    while True:
        op = f.read(1)
        if not op: break
        n, = struct.unpack("<Q", f.read(8)); body = f.read(n)
        if op[0] == 0x0B:  # Statistics
            start, end = struct.unpack_from("<QQ", body, 8 + 2 + 4 + 4 + 4 + 4)
            t = start + int((end - start) * frac)
            print(f"{t // 10**9}.{t % 10**9:09d}")
            print(f"range {start/1e9:.3f} .. {end/1e9:.3f} ({(end-start)/1e9:.1f} s)", file=sys.stderr)
            break
        if op[0] == 0x02: break
