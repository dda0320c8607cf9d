"""The tensor files raygate's PyTorch comparisons exchange (tests/tensor_file.hpp is the C++
side): a sequence of records, each
  u32 name length, name (UTF-8), u32 ndim, ndim x u32 dims, float32 data (C order),
all little-endian."""
import struct

import torch


def read_tensors(path):
    """{name: float32 tensor} in the file's order."""
    out = {}
    with open(path, "rb") as f:
        data = f.read()
    pos = 0
    while pos < len(data):
        (n,) = struct.unpack_from("<I", data, pos)
        pos += 4
        name = data[pos:pos + n].decode()
        pos += n
        (ndim,) = struct.unpack_from("<I", data, pos)
        pos += 4
        dims = struct.unpack_from("<%dI" % ndim, data, pos)
        pos += 4 * ndim
        count = 1
        for d in dims:
            count *= d
        t = torch.frombuffer(bytearray(data[pos:pos + 4 * count]), dtype=torch.float32).reshape(dims) if count else torch.zeros(dims)
        pos += 4 * count
        out[name] = t.clone()
    return out


def write_tensors(path, tensors):
    """tensors: {name: tensor}, written as float32 in the dict's order."""
    with open(path, "wb") as f:
        for name, t in tensors.items():
            t = t.detach().to(torch.float32).contiguous()
            b = name.encode()
            f.write(struct.pack("<I", len(b)) + b)
            f.write(struct.pack("<I", t.dim()) + struct.pack("<%dI" % t.dim(), *t.shape))
            f.write(t.numpy().tobytes())
