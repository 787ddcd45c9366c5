#!/usr/bin/env python3
# Writes the seed corpora of tests/fuzz/corpus/ that are not hand-written text (the binary
# model files and the fakenect recordings), byte for byte in the formats of the writers in
# storage/files/*_file.cpp and drivers/depth/fakenect_recording.cpp (the valid_*, raw11_* and mm_*
# seeds are accepted by the parsers; checked when they were made). Run from anywhere; rewrites
# only the files it names. Kept small on purpose (a few KB a target; a damaged hash is one
# mutation away, and the targets parse every model input with its hash made right as well).
import math
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))


def out(target, name, data):
    d = os.path.join(HERE, 'corpus', target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), 'wb') as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def fnv1a(b):
    h = 1469598103934665603
    for c in b:
        h ^= c
        h = (h * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def sealed(b):
    return b + struct.pack('<Q', fnv1a(b))


# --- face model (FMHM v2, face_model_to_bytes): N = 100 points on a sphere cap, K modes.
def face_model(n, k, version=2):
    b = b'FMHM\r\n\x1a\n' + struct.pack('<IIf', version, n, 0.004)
    if version >= 2:
        b += struct.pack('<I', k)
    for i in range(n):
        th, ph = 0.3 + 1.2 * (i % 10) / 10, 0.2 + 1.0 * (i // 10) / 10
        nx, ny, nz = math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)
        nrm = struct.unpack('<3f', struct.pack('<3f', nx, ny, nz))
        b += struct.pack('<6f', 0.09 * nx, 0.09 * ny, 0.09 * nz, *nrm)
    b += bytes(1 if i < 70 else 2 for i in range(n))
    for m in range(k):
        for i in range(n):
            b += struct.pack('<3f', 0.001 * (m + 1), -0.0005 * (i % 3), 0.0)
    return sealed(b)


fm = face_model(100, 1)
out('face_model', 'valid_v2_100pts_1mode.fmhm', fm)
out('face_model', 'valid_v1_100pts.fmhm', face_model(100, 0, version=1))
out('face_model', 'truncated.fmhm', fm[:60])
out('face_model', 'version3.fmhm', b'FMHM\r\n\x1a\n' + struct.pack('<IIfI', 3, 100, 0.004, 0))


# --- shape model (FMSSM v1, shape_model_to_bytes): P = 50 surface points, K modes.
def shape_model(p, k):
    b = b'FMSSM\r\n\x1a' + struct.pack('<IIII', 1, p, k, 12)
    b += b''.join(struct.pack('<I', 3 * i) for i in range(p))
    rows = 3 * (p + 4)
    b += b''.join(struct.pack('<d', 0.001 * ((i * 37) % 101) - 0.05) for i in range(rows))
    b += b''.join(struct.pack('<d', 1e-4 / (m + 1)) for m in range(k))
    for m in range(k):
        b += b''.join(struct.pack('<f', (1.0 if i == m else 0.0)) for i in range(rows))
    return sealed(b)


sm = shape_model(50, 2)
out('shape_model', 'valid_50pts_2modes.fmssm', sm)
out('shape_model', 'too_many_modes.fmssm', b'FMSSM\r\n\x1a' + struct.pack('<IIII', 1, 50, 501, 1))


# --- fakenect recordings (FakenectWriter, ReplaySource): files after "==> NAME <==" lines.
def pgm16(w, h, values):
    return b'P5 %d %d 65535\n' % (w, h) + b''.join(struct.pack('<H', v) for v in values)


def sidecar(w, h, fmt='raw11'):
    return ('{\n  "sensor": "kinect1",\n  "intrinsics": {"fx": 5.8, "fy": 5.8, "cx": %.1f, "cy": %.1f, '
            '"width": %d, "height": %d},\n  "depth_format": "%s",\n  "frames": 3\n}\n' % (w / 2, h / 2, w, h, fmt)).encode()


def recording(files):
    return b'\n'.join(b'==> ' + name.encode() + b' <==\n' + content for name, content in files)


W, H = 8, 4
frames = [('d-%f-%u.pgm' % (1.0 + i / 30, 1000 + 100 * i), pgm16(W, H, [(v * 61 + i) % 2048 for v in range(W * H)]))
          for i in range(3)]
accel = ('a-1.010000-1050.dump', struct.pack('<3hbbi', 0, 819, 0, 0, 0, 0))
index = ''.join(n + '\n' for n, _ in frames[:2]) + accel[0] + '\nr-1.020000-1070.ppm\n' + frames[2][0] + '\n'
out('fakenect', 'raw11_three_frames.rec',
    recording([('INDEX.txt', index.encode()), ('facemorph.json', sidecar(W, H))] + frames + [accel]))
mm = [('d-0.500000-7.pgm', pgm16(W, H, [800 + v for v in range(W * H)])), ('d-0.533333-8.pgm', pgm16(W, H, [0] * (W * H)))]
out('fakenect', 'mm_two_frames.rec',
    recording([('INDEX.txt', ''.join(n + '\r\n' for n, _ in mm).encode()), ('facemorph.json', sidecar(W, H, 'mm'))] + mm))
# Missing, truncated, duplicated and out-of-order frames, a frame beyond 11 bits.
bad = [('d-2.000000-5.pgm', pgm16(W, H, [5] * (W * H))), ('d-1.900000-6.pgm', pgm16(W, H, [6] * (W * H))),
       ('d-2.100000-5.pgm', pgm16(W, H, [7] * (W * H))), ('d-2.200000-9.pgm', pgm16(W, H, [4095] * (W * H))),
       ('d-2.300000-10.pgm', pgm16(W, H, [1] * (W * H))[:-3])]
idx = ''.join(n + '\n' for n, _ in bad) + 'd-2.400000-11.pgm\nx-1-1.txt\n'
out('fakenect', 'damaged_frames.rec', recording([('INDEX.txt', idx.encode()), ('facemorph.json', sidecar(W, H))] + bad))
out('fakenect', 'no_sidecar_bad_index.rec', recording([('INDEX.txt', b'not a frame name\n../d-1-1.pgm\n')]))
