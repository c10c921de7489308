#!/usr/bin/env python3
"""Counts the pixels of given colours in a PNG (8-bit RGB/RGBA, non-interlaced: what Chromium
writes). Usage: png_colors.py FILE NAME=#rrggbb[,#rrggbb...]:MIN ...  Exit 1 when a colour set
has fewer than MIN pixels within a distance of 24 (anti-aliasing), printing the counts."""
import struct, sys, zlib


def read_png(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, w = 8, b"", None
    while pos < len(data):
        n, typ = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        pos += 12 + n
        if typ == b"IHDR":
            w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and ctype in (2, 6) and interlace == 0, (depth, ctype, interlace)
            bpp = 3 if ctype == 2 else 4
        elif typ == b"IDAT":
            idat += body
        elif typ == b"IEND":
            break
    raw = zlib.decompress(idat)
    stride = w * bpp
    rows, prev, i = [], bytearray(stride), 0
    for _ in range(h):
        f = raw[i]
        line = bytearray(raw[i + 1:i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if f == 1:
                line[x] = (line[x] + a) & 255
            elif f == 2:
                line[x] = (line[x] + b) & 255
            elif f == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    return w, h, bpp, rows


def main():
    w, h, bpp, rows = read_png(sys.argv[1])
    wanted = []
    for arg in sys.argv[2:]:
        name, rest = arg.split("=", 1)
        cols, mn = rest.rsplit(":", 1)
        rgb = [tuple(int(c[k:k + 2], 16) for k in (1, 3, 5)) for c in cols.split(",")]
        wanted.append((name, rgb, int(mn)))
    counts = {name: 0 for name, _, _ in wanted}
    for line in rows:
        for x in range(0, w * bpp, bpp):
            r, g, b = line[x], line[x + 1], line[x + 2]
            if r > 235 and g > 235 and b > 235:
                continue
            for name, rgb, _ in wanted:
                for (R, G, B) in rgb:
                    if abs(r - R) + abs(g - G) + abs(b - B) <= 24:
                        counts[name] += 1
                        break
    ok = True
    for name, _, mn in wanted:
        good = counts[name] >= mn
        ok &= good
        print(f"{'ok' if good else 'MISSING'}: {name}: {counts[name]} pixels (>= {mn}) in a {w}x{h} screenshot")
    sys.exit(0 if ok else 1)


main()
