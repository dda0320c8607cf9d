#!/usr/bin/python3
"""Reads a raygate shard with plain h5py and numpy (no plugins) and prints it as JSON.

Usage: /usr/bin/python3 scripts/read_shard.py SHARD.h5

An example reader for docs/dataset.md, and the other half of tests/dataset_h5py_test.cpp,
which compares what it prints with the C++ reader. It also re-checks the checksums the way
any reader can: CRC-32 (zlib.crc32) of each array's bytes and of each stored frame chunk.
"""
import json
import sys
import zlib

import h5py
import numpy as np


def text(value):
    """Fixed-length string attributes come back as bytes; make them str."""
    return value.decode() if isinstance(value, bytes) else str(value)


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    path = sys.argv[1]
    with h5py.File(path, "r") as f:
        attrs = {k: f.attrs[k] for k in f.attrs}
        out = {
            "format": text(attrs["format"]),
            "schema_version": int(attrs["schema_version"]),
            "tool_version": text(attrs["tool_version"]),
            "config": json.loads(attrs["config"]),
            "height": int(attrs["height"]),
            "width": int(attrs["width"]),
            "num_steps": int(attrs["num_steps"]),
            "num_episodes": int(attrs["num_episodes"]),
            "vocabulary": json.loads(attrs["vocabulary"]) if "vocabulary" in attrs else [],
        }

        # Per-step arrays: one row per recorded state.
        for name in ["oracle_action", "action", "actor", "episode", "step"]:
            out[name] = f[name][:].tolist()

        # Episode table: one dataset per column; strings via .asstr().
        episodes = {}
        for name, column in f["episodes"].items():
            if column.dtype.kind == "S":
                episodes[name] = column.asstr()[:].tolist()
            else:
                episodes[name] = column[:].tolist()
        # Token rows are padded with -1.
        episodes["tokens"] = [[t for t in row if t >= 0] for row in episodes["tokens"]]
        out["episodes"] = episodes

        # Checksums: every array's bytes, then every frame chunk as stored.
        sums = json.loads(attrs["checksums"])["datasets"]
        bad = [name for name, crc in sums.items() if zlib.crc32(f[name][:].tobytes()) != crc]
        frames = f["frames"]  # uint8 [N, H, W, 3], one frame per gzip chunk
        stored = f["checksums/frames"][:]
        for i in range(frames.shape[0]):
            _, chunk = frames.id.read_direct_chunk((i, 0, 0, 0))
            if zlib.crc32(chunk) != stored[i]:
                bad.append("frame %d" % i)
        out["bad_checksums"] = bad

        # Frames decode with h5py's own gzip filter: CRC-32 of each frame's pixels.
        out["frame_crc32"] = [zlib.crc32(frames[i].tobytes()) for i in range(frames.shape[0])]
        out["frame_shape"] = list(frames.shape)
        out["frame_mean"] = float(np.mean(frames[0])) if frames.shape[0] else 0.0
    json.dump(out, sys.stdout)
    print()


if __name__ == "__main__":
    main()
