#!/usr/bin/python3
# The ceiling of a bz2 bag's read + decode speed-up (docs/benchmarks.md): libbz2 decompression
# alone (Python's bz2 module, the same libbz2 as heed and python3-rosbag) of every chunk of a ROS 1
# bag, best CPU time of 5. Usage: /usr/bin/python3 bench/bz2_ceiling.py BAG
import sys, struct, time, bz2
path = sys.argv[1]
data = open(path, 'rb').read()
pos = len(b'#ROSBAG V2.0\n')
chunks = []
while pos + 4 <= len(data):
    hl, = struct.unpack_from('<I', data, pos); pos += 4
    h = data[pos:pos + hl]; pos += hl
    dl, = struct.unpack_from('<I', data, pos); pos += 4
    fields = {}
    i = 0
    while i < len(h):
        fl, = struct.unpack_from('<I', h, i); i += 4
        k, v = h[i:i + fl].split(b'=', 1); i += fl
        fields[k] = v
    if fields.get(b'op') == b'\x05':
        chunks.append((fields[b'compression'], data[pos:pos + dl]))
    pos += dl
best = None
for _ in range(5):
    c0 = time.process_time()
    out = 0
    for comp, payload in chunks:
        if comp == b'bz2':
            out += len(bz2.decompress(payload))
    c = time.process_time() - c0
    best = c if best is None else min(best, c)
print("%d chunks, %d bytes compressed -> %d bytes; libbz2 decompression alone: best of 5 %.3f s CPU"
      % (len(chunks), sum(len(p) for _, p in chunks), out, best))
