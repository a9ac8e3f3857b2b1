"""PFM/PPM to 8-bit PNG for the reports (standard library only).

Float images become sRGB at exposure 1: each value clamped to [0, 1], then the sRGB curve, then
rounded to 8 bits, as rtbench's own 8-bit writers do (common/src/image.cpp toByteValue). PPM files are
8-bit already and are copied byte for byte into the PNG.
"""
import array
import os
import struct
import sys
import zlib


def read_pfm(path):
    """(width, height, [r, g, b, ...] top row first) of a colour PFM."""
    with open(path, "rb") as fh:
        data = fh.read()
    parts = data.split(b"\n", 3)
    if len(parts) < 4 or parts[0].strip() != b"PF":
        raise ValueError(f"{path}: not a colour PFM")
    w, h = (int(x) for x in parts[1].split())
    scale = float(parts[2])
    body = parts[3]
    n = w * h * 3
    if len(body) < 4 * n:
        raise ValueError(f"{path}: {len(body)} bytes of pixels, {4 * n} expected for {w}x{h}")
    vals = array.array("f")
    vals.frombytes(body[:4 * n])
    if (scale < 0) != (sys.byteorder == "little"):
        vals.byteswap()
    rows = [vals[(h - 1 - j) * w * 3:(h - j) * w * 3] for j in range(h)]  # PFM stores the bottom row first
    return w, h, rows


def read_ppm(path):
    with open(path, "rb") as fh:
        data = fh.read()
    tokens, pos = [], 0
    while len(tokens) < 4:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos)
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        tokens.append(data[pos:end])
        pos = end
    if tokens[0] != b"P6" or int(tokens[3]) != 255:
        raise ValueError(f"{path}: not an 8-bit binary PPM")
    w, h = int(tokens[1]), int(tokens[2])
    pix = data[pos + 1:pos + 1 + w * h * 3]
    return w, h, [pix[j * w * 3:(j + 1) * w * 3] for j in range(h)]


def srgb_byte(v):
    if not v > 0:  # also NaN
        return 0
    if v >= 1:
        return 255
    v = 12.92 * v if v <= 0.0031308 else 1.055 * v ** (1 / 2.4) - 0.055
    return int(v * 255 + 0.5)


def png_bytes(w, h, rows):
    """An 8-bit RGB PNG of rows (bytes, w*3 each)."""
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)
    raw = b"".join(b"\x00" + bytes(r) for r in rows)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def convert(src, dst):
    ext = os.path.splitext(src)[1].lower()
    if ext == ".pfm":
        w, h, rows = read_pfm(src)
        cache = {}

        def byte(v):
            b = cache.get(v)
            if b is None:
                b = cache[v] = srgb_byte(v)
            return b
        rows = [bytes(byte(v) for v in r) for r in rows]
    elif ext == ".ppm":
        w, h, rows = read_ppm(src)
    else:
        raise ValueError(f"{src}: no converter for {ext} (PFM and PPM only)")
    os.makedirs(os.path.dirname(dst) or ".", exist_ok=True)
    tmp = dst + ".partial"
    with open(tmp, "wb") as fh:
        fh.write(png_bytes(w, h, rows))
    os.replace(tmp, dst)


def convert_once(src, dst):
    """Converts unless dst is already newer than src (so re-running the report redoes nothing)."""
    if os.path.exists(dst) and os.path.getmtime(dst) >= os.path.getmtime(src):
        return False
    convert(src, dst)
    return True
