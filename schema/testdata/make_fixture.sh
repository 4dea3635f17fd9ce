#!/usr/bin/env bash
# Makes schema/testdata/vN.db: a tiny map in the current schema (3 frames of 8x6 PNG, odometry for
# two, a camera with fx = 40) with mapctl. Run it once when a new schema version is released and
# commit the file as vN.db; the store test opens every committed vN.db and reads it back.
# Usage: schema/testdata/make_fixture.sh BUILD_DIR OUT.db
set -euo pipefail
build=$1
out=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir "$tmp/frames"
python3 - "$tmp/frames" <<'PY'
import struct, sys, zlib
def png(path, w, h, seed):
    rows = b"".join(b"\x00" + bytes((seed * 31 + x * 17 + y * 7) % 256 for x in range(w)) for y in range(h))
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) \
        + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b"")
    open(path, "wb").write(data)
for i in range(3):
    png(f"{sys.argv[1]}/f{i}.png", 8, 6, i)
PY
cat > "$tmp/cam.yaml" <<'Y'
image_width: 8
image_height: 6
camera_matrix: {rows: 3, cols: 3, data: [40, 0, 4, 0, 40, 3, 0, 0, 1]}
distortion_coefficients: {rows: 1, cols: 4, data: [0.01, 0, 0, 0]}
Y
printf 'frame,timestamp,x,y,theta\nf0.png,0.0,0,0,0\n2,0.2,0.1,0.0,0.05\n' > "$tmp/odom.csv"
rm -f "$out"
"$build/mapctl/mapctl" -q import "$out" --name fixture --images "$tmp/frames" --camera "$tmp/cam.yaml" \
  --odometry "$tmp/odom.csv"
