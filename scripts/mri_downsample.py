#!/usr/bin/env python3
"""Downsample the Colin27 T1 head (ch2.nii.gz, 181x217x181 uint8, 1 mm) by 2
on every axis into a small NIfTI-1 fixture (91x109x91 uint8, 2 mm, gzipped).

Python 3 standard library only. Each output voxel is the rounded mean of the
(up to) 2x2x2 input voxels it covers (the last block on an odd axis has one
layer). Header: a fresh little-endian NIfTI-1 header with pixdim 2 mm, no
extensions, scl_slope 1, the original qform/sform dropped (our importer does
not use orientation).

Usage: mri_downsample.py IN_ch2.nii.gz OUT.nii.gz
"""
import gzip
import struct
import sys


def read_nifti(path):
    raw = gzip.open(path).read() if open(path, 'rb').read(2) == b'\x1f\x8b' else open(path, 'rb').read()
    end = '<' if struct.unpack('<i', raw[:4])[0] == 348 else '>'
    if struct.unpack(end + 'i', raw[:4])[0] != 348 or raw[344:347] != b'n+1':
        sys.exit(f'{path}: not a NIfTI-1 single file')
    dim = struct.unpack(end + '8h', raw[40:56])
    datatype, bitpix = struct.unpack(end + '2h', raw[70:74])
    vox_offset = int(struct.unpack(end + 'f', raw[108:112])[0])
    if datatype != 2 or dim[0] != 3:
        sys.exit(f'{path}: expected a 3D uint8 volume, got datatype {datatype} dim {dim}')
    nx, ny, nz = dim[1:4]
    data = raw[vox_offset:vox_offset + nx * ny * nz]
    if len(data) != nx * ny * nz:
        sys.exit(f'{path}: truncated voxel data')
    return (nx, ny, nz), data


def downsample(dims, data):
    nx, ny, nz = dims
    mx, my, mz = (nx + 1) // 2, (ny + 1) // 2, (nz + 1) // 2
    out = bytearray(mx * my * mz)
    for z in range(mz):
        zs = [k for k in (2 * z, 2 * z + 1) if k < nz]
        for y in range(my):
            ys = [k for k in (2 * y, 2 * y + 1) if k < ny]
            for x in range(mx):
                xs = [k for k in (2 * x, 2 * x + 1) if k < nx]
                s = 0
                n = 0
                for k in zs:
                    for j in ys:
                        row = (k * ny + j) * nx
                        for i in xs:
                            s += data[row + i]
                            n += 1
                out[(z * my + y) * mx + x] = (s + n // 2) // n
    return (mx, my, mz), bytes(out)


def write_nifti(path, dims, spacing, data):
    h = bytearray(352)
    struct.pack_into('<i', h, 0, 348)
    struct.pack_into('<8h', h, 40, 3, dims[0], dims[1], dims[2], 1, 1, 1, 1)
    struct.pack_into('<2h', h, 70, 2, 8)
    struct.pack_into('<8f', h, 76, 1.0, spacing, spacing, spacing, 1.0, 1.0, 1.0, 1.0)
    struct.pack_into('<f', h, 108, 352.0)
    struct.pack_into('<f', h, 112, 1.0)
    struct.pack_into('<B', h, 123, 10)  # xyzt_units: mm, s
    h[148:148 + 40] = b'Colin27 T1 (ch2), 2x downsampled'.ljust(40, b'\0')[:40]
    h[344:348] = b'n+1\0'
    # mtime=0 keeps the output byte-identical from run to run.
    with open(path, 'wb') as f:
        f.write(gzip.compress(bytes(h) + data, compresslevel=9, mtime=0))


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    dims, data = read_nifti(sys.argv[1])
    dims2, data2 = downsample(dims, data)
    write_nifti(sys.argv[2], dims2, 2.0, data2)
    print(f'{dims} -> {dims2}, range {min(data2)}..{max(data2)}')


if __name__ == '__main__':
    main()
