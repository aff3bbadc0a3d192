#!/usr/bin/env python3
"""Crop the Levitus (1982) climatology to the Sea of Japan fixture.

Python 3 standard library only (with scripts/netcdf3.py beside it). Reads
levitus_climatology.cdf (Debian ferret-datasets 7.6.0-5) and writes a small
netCDF-3 classic file with the same variable names, attributes and layout
(TEMP, SALT as float32 [depth, lat, lon]; axes XAXLEVITR, YAXLEVITR,
ZAXLEVITR, ZAXLEVITRedges), keeping all 20 depths and the 1-degree cells whose
centres lie in 126.5..142.5 E and 32.5..52.5 N: the 127-142 E, 33-52 N region
plus one cell of margin on each side, so that interpolation at the region's
edge has neighbours. Land stays the fill value -1e10.

Usage: levitus_crop.py IN_levitus_climatology.cdf OUT.nc
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import netcdf3  # noqa: E402

LON = (126.5, 142.5)
LAT = (32.5, 52.5)


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    r = netcdf3.Reader(open(sys.argv[1], 'rb').read())
    lon = r.read('XAXLEVITR')
    lat = r.read('YAXLEVITR')
    depth = r.read('ZAXLEVITR')
    edges = r.read('ZAXLEVITRedges')
    xi = [i for i, v in enumerate(lon) if LON[0] <= v <= LON[1]]
    yi = [j for j, v in enumerate(lat) if LAT[0] <= v <= LAT[1]]
    nx, ny, nz = len(lon), len(lat), len(depth)
    variables = [
        ('XAXLEVITR', ['XAXLEVITR'], 6, r.vars['XAXLEVITR']['attrs'], [lon[i] for i in xi]),
        ('YAXLEVITR', ['YAXLEVITR'], 6, r.vars['YAXLEVITR']['attrs'], [lat[j] for j in yi]),
        ('ZAXLEVITR', ['ZAXLEVITR'], 6, r.vars['ZAXLEVITR']['attrs'], depth),
        ('ZAXLEVITRedges', ['ZAXLEVITRedges'], 6, r.vars['ZAXLEVITRedges']['attrs'], edges),
    ]
    for name in ('TEMP', 'SALT'):
        full = r.read(name)
        crop = [full[(k * ny + j) * nx + i] for k in range(nz) for j in yi for i in xi]
        variables.append((name, ['ZAXLEVITR', 'YAXLEVITR', 'XAXLEVITR'], 5, r.vars[name]['attrs'], crop))
    attrs = dict(r.attrs)
    attrs['history'] = (2, attrs.get('history', (2, ''))[1] + '; cropped to %g..%g E, %g..%g N by scripts/levitus_crop.py' % (LON + LAT))
    dims = [('XAXLEVITR', len(xi)), ('YAXLEVITR', len(yi)), ('ZAXLEVITR', nz), ('ZAXLEVITRedges', len(edges))]
    netcdf3.write(sys.argv[2], dims, attrs, variables)
    print('lon %g..%g (%d), lat %g..%g (%d), %d depths' % (lon[xi[0]], lon[xi[-1]], len(xi), lat[yi[0]], lat[yi[-1]], len(yi), nz))


if __name__ == '__main__':
    main()
