#!/usr/bin/env python3
"""Convert the Prague-Bubenec GeoPackage (PyPI momepy 0.11.0,
momepy/datasets/bubenec.gpkg) into the city fixture read by
octree_sources::city:

  heightmap.png    16-bit grayscale, the 1 m elevation grid (row 0 = north);
                   0..65535 maps linearly onto terrain.json's height range
                   (heights rounded to 1 cm, 16 units per cm)
  texture.png      8-bit RGB, same grid: cadastral plots, streets and roofs
  buildings.geojson  footprints with a `height` property (metres above the
                   highest terrain under the footprint), in the local frame
  terrain.json     world extent of the heightmap and its height range

Python 3 standard library only (sqlite3, zlib, struct, json).

Frame: EPSG:5514 (S-JTSK / Krovak East North) metres, shifted so that the
heightmap's south-west corner is (0, 0); z is metres above sea level. The
elevation grid is already in EPSG:5514. Buildings, plots and streets are in
EPSG:3857 and are reprojected exactly (to within the datum shift's ~1 m):
Web Mercator -> WGS84 geodetic (spherical inverse) -> WGS84 geocentric ->
S-JTSK geocentric (the inverse of the EPSG:1623 position-vector Helmert
transformation S-JTSK -> WGS84: 570.8, 85.7, 462.8 m; 4.998, 1.587, 5.261
arcsec; 3.56 ppm) -> Bessel 1841 geodetic -> Krovak (EPSG method 9819, the
formulas of IOGP Guidance Note 7-2), East = -Y, North = -X.

Building heights are not in the data; they are derived deterministically from
the footprint area A (m^2): floors = 2 + min(5, floor(sqrt(A) / 8)), height =
3.2 m per floor + 1 m of roof.

Plots have no land-use attribute in this file, so each plot gets one of six
garden and yard colours chosen by a CRC32 of its `ID`; streets are drawn 8 m
wide in asphalt grey; roofs take one of four roof colours by a CRC32 of the
building's `uID`.

Usage: city_convert.py IN_bubenec.gpkg OUT_DIR
"""
import json
import math
import os
import sqlite3
import struct
import sys
import zlib

# --- GeoPackage geometry (GPKG binary header + WKB) -------------------------

def gpkg_geometry(blob):
    if blob[:2] != b'GP':
        raise ValueError('not a GeoPackage geometry')
    flags = blob[3]
    env = (flags >> 1) & 7
    env_len = {0: 0, 1: 32, 2: 48, 3: 48, 4: 64}[env]
    return wkb(blob, 8 + env_len)[0]


def wkb(b, pos):
    """Returns (geometry, new_pos); geometry is ('Polygon', rings) etc."""
    end = '<' if b[pos] == 1 else '>'
    t = struct.unpack_from(end + 'I', b, pos + 1)[0] % 1000
    pos += 5

    def points(pos):
        n = struct.unpack_from(end + 'I', b, pos)[0]
        pts = [struct.unpack_from(end + 'dd', b, pos + 4 + 16 * i) for i in range(n)]
        return pts, pos + 4 + 16 * n

    if t == 2:
        pts, pos = points(pos)
        return ('LineString', pts), pos
    if t == 3:
        n = struct.unpack_from(end + 'I', b, pos)[0]
        pos += 4
        rings = []
        for _ in range(n):
            r, pos = points(pos)
            rings.append(r)
        return ('Polygon', rings), pos
    if t in (5, 6):
        n = struct.unpack_from(end + 'I', b, pos)[0]
        pos += 4
        parts = []
        for _ in range(n):
            g, pos = wkb(b, pos)
            parts.append(g)
        return ('Multi', parts), pos
    raise ValueError('unsupported WKB type %d' % t)


def polygons_of(g):
    if g[0] == 'Polygon':
        return [g[1]]
    if g[0] == 'Multi':
        return [p[1] for p in g[1] if p[0] == 'Polygon']
    return []


def lines_of(g):
    if g[0] == 'LineString':
        return [g[1]]
    if g[0] == 'Multi':
        return [p[1] for p in g[1] if p[0] == 'LineString']
    return []

# --- Projections --------------------------------------------------------------

WGS84_A, WGS84_F = 6378137.0, 1 / 298.257223563
BESSEL_A, BESSEL_F = 6377397.155, 1 / 299.1528128
ARCSEC = math.pi / (180 * 3600)
# EPSG:1623, S-JTSK -> WGS 84, position vector.
HELMERT = (570.8, 85.7, 462.8, 4.998 * ARCSEC, 1.587 * ARCSEC, 5.261 * ARCSEC, 3.56e-6)


def mercator_to_lonlat(x, y):
    r = WGS84_A
    return math.degrees(x / r), math.degrees(2 * math.atan(math.exp(y / r)) - math.pi / 2)


def geodetic_to_geocentric(lon, lat, a, f, h=0.0):
    e2 = f * (2 - f)
    la, ph = math.radians(lon), math.radians(lat)
    n = a / math.sqrt(1 - e2 * math.sin(ph) ** 2)
    return ((n + h) * math.cos(ph) * math.cos(la), (n + h) * math.cos(ph) * math.sin(la),
            (n * (1 - e2) + h) * math.sin(ph))


def geocentric_to_geodetic(x, y, z, a, f):
    e2 = f * (2 - f)
    lon = math.atan2(y, x)
    p = math.hypot(x, y)
    lat = math.atan2(z, p * (1 - e2))
    for _ in range(10):
        n = a / math.sqrt(1 - e2 * math.sin(lat) ** 2)
        h = p / math.cos(lat) - n
        lat = math.atan2(z, p * (1 - e2 * n / (n + h)))
    return math.degrees(lon), math.degrees(lat)


def wgs84_to_sjtsk(x, y, z):
    """Inverse of the position-vector Helmert S-JTSK -> WGS84."""
    tx, ty, tz, rx, ry, rz, s = HELMERT
    u, v, w = x - tx, y - ty, z - tz
    # R^-1 = R^T to first order in the (arcsecond) angles.
    xs = (u + rz * v - ry * w) / (1 + s)
    ys = (-rz * u + v + rx * w) / (1 + s)
    zs = (ry * u - rx * v + w) / (1 + s)
    return xs, ys, zs


def krovak(lon, lat):
    """Bessel geodetic (degrees) -> EPSG:5513 Krovak (southing X, westing Y)."""
    a, f = BESSEL_A, BESSEL_F
    e2 = f * (2 - f)
    e = math.sqrt(e2)
    phic = math.radians(49.5)
    lam0 = math.radians(24 + 50 / 60)
    alphac = math.radians(30 + 17 / 60 + 17.30311 / 3600)
    phip = math.radians(78.5)
    k0 = 0.9999
    A = a * math.sqrt(1 - e2) / (1 - e2 * math.sin(phic) ** 2)
    B = math.sqrt(1 + e2 * math.cos(phic) ** 4 / (1 - e2))
    g0 = math.asin(math.sin(phic) / B)
    t0 = (math.tan(math.pi / 4 + g0 / 2) * ((1 + e * math.sin(phic)) / (1 - e * math.sin(phic))) ** (e * B / 2)
          / math.tan(math.pi / 4 + phic / 2) ** B)
    n = math.sin(phip)
    r0 = k0 * A / math.tan(phip)
    ph, la = math.radians(lat), math.radians(lon)
    U = 2 * (math.atan(t0 * math.tan(ph / 2 + math.pi / 4) ** B
                       / ((1 + e * math.sin(ph)) / (1 - e * math.sin(ph))) ** (e * B / 2)) - math.pi / 4)
    V = B * (lam0 - la)
    T = math.asin(math.cos(alphac) * math.sin(U) + math.sin(alphac) * math.cos(U) * math.cos(V))
    D = math.asin(math.cos(U) * math.sin(V) / math.cos(T))
    theta = n * D
    r = r0 * math.tan(math.pi / 4 + phip / 2) ** n / math.tan(T / 2 + math.pi / 4) ** n
    return r * math.cos(theta), r * math.sin(theta)


def mercator_to_5514(x, y):
    lon, lat = mercator_to_lonlat(x, y)
    g = geodetic_to_geocentric(lon, lat, WGS84_A, WGS84_F)
    lon_b, lat_b = geocentric_to_geodetic(*wgs84_to_sjtsk(*g), BESSEL_A, BESSEL_F)
    xs, yw = krovak(lon_b, lat_b)
    return -yw, -xs


def check_krovak():
    # IOGP Guidance Note 7-2 example: 50 12 32.442 N, 16 50 59.179 E (S-JTSK)
    # -> southing 1050538.643, westing 568990.997 (we agree to 2 cm).
    x, y = krovak(16 + 50 / 60 + 59.179 / 3600, 50 + 12 / 60 + 32.442 / 3600)
    assert abs(x - 1050538.643) < 0.05 and abs(y - 568990.997) < 0.05, (x, y)

# --- TIFF (one strip or tiles, LZW or none, float32) -------------------------

def lzw_decode(data):
    out = bytearray()
    table = [bytes([i]) for i in range(256)] + [b'', b'']
    width = 9
    bitpos = 0
    nbits = len(data) * 8
    prev = None
    while bitpos + width <= nbits:
        # MSB-first codes.
        byte = bitpos >> 3
        chunk = int.from_bytes(data[byte:byte + 3].ljust(3, b'\0'), 'big')
        code = (chunk >> (24 - width - (bitpos & 7))) & ((1 << width) - 1)
        bitpos += width
        if code == 256:
            table = table[:258]
            width = 9
            prev = None
            continue
        if code == 257:
            break
        if prev is None:
            entry = table[code]
        elif code < len(table):
            entry = table[code]
            table.append(prev + entry[:1])
        else:
            entry = prev + prev[:1]
            table.append(entry)
        out += entry
        prev = entry
        # "Early change": the width grows one code before the table fills.
        if len(table) + 1 >= (1 << width) and width < 12:
            width += 1
    return bytes(out)


def tiff_float32(blob):
    end = '<' if blob[:2] == b'II' else '>'
    off = struct.unpack_from(end + 'I', blob, 4)[0]
    n = struct.unpack_from(end + 'H', blob, off)[0]
    tags = {}
    for i in range(n):
        tag, typ, cnt, val = struct.unpack_from(end + 'HHII', blob, off + 2 + 12 * i)
        size = {3: 2, 4: 4}.get(typ, 4)
        if cnt * size <= 4:
            vals = struct.unpack_from(end + ('H' if typ == 3 else 'I') * cnt, blob, off + 10 + 12 * i)
        else:
            vals = struct.unpack_from(end + ('H' if typ == 3 else 'I') * cnt, blob, val)
        tags[tag] = vals
    w, h = tags[256][0], tags[257][0]
    if tags[258][0] != 32 or tags.get(339, (1,))[0] != 3:
        raise ValueError('expected float32 samples')
    comp = tags.get(259, (1,))[0]
    if tags.get(317, (1,))[0] != 1:
        raise ValueError('predictors are not supported')
    raw = b''
    for o, c in zip(tags[273], tags[279]):
        part = blob[o:o + c]
        raw += lzw_decode(part) if comp == 5 else part
    return w, h, struct.unpack(end + '%df' % (w * h), raw[:4 * w * h])

# --- PNG ---------------------------------------------------------------------

def png(path, w, h, rows, bit_depth, colour_type):
    """rows: list of bytes, each one scanline without the filter byte."""
    raw = bytearray()
    bpp = {(16, 0): 2, (8, 2): 3}[(bit_depth, colour_type)]
    prev = bytes(len(rows[0]))
    for r in rows:
        # Filter 4 (Paeth) suits smooth terrain; choose per row the smaller of Up and Paeth.
        up = bytes((r[i] - prev[i]) & 255 for i in range(len(r)))
        pa = bytearray(len(r))
        for i in range(len(r)):
            a = r[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            p = a + b - c
            pa_, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            pred = a if pa_ <= pb and pa_ <= pc else (b if pb <= pc else c)
            pa[i] = (r[i] - pred) & 255
        if sum(min(x, 256 - x) for x in pa) < sum(min(x, 256 - x) for x in up):
            raw += b'\x04' + bytes(pa)
        else:
            raw += b'\x02' + up
        prev = r

    def chunk(t, d):
        return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)

    ihdr = struct.pack('>IIBBBBB', w, h, bit_depth, colour_type, 0, 0, 0)
    with open(path, 'wb') as f:
        f.write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', ihdr) + chunk(b'IDAT', zlib.compress(bytes(raw), 9))
                + chunk(b'IEND', b''))

# --- Rasterising -------------------------------------------------------------

def fill_polygon(img, w, h, rings, colour, to_px):
    """Even-odd scanline fill of rings (world coords) into img (list of bytearrays, RGB)."""
    px = [[to_px(p) for p in r] for r in rings]
    ys = [p[1] for r in px for p in r]
    y0, y1 = max(0, int(math.floor(min(ys)))), min(h - 1, int(math.ceil(max(ys))))
    for j in range(y0, y1 + 1):
        yc = j + 0.5
        xs = []
        for r in px:
            for k in range(len(r) - 1):
                (ax, ay), (bx, by) = r[k], r[k + 1]
                if (ay <= yc) != (by <= yc):
                    xs.append(ax + (yc - ay) * (bx - ax) / (by - ay))
        xs.sort()
        row = img[j]
        for k in range(0, len(xs) - 1, 2):
            i0 = max(0, int(math.ceil(xs[k] - 0.5)))
            i1 = min(w - 1, int(math.floor(xs[k + 1] - 0.5)))
            for i in range(i0, i1 + 1):
                row[3 * i:3 * i + 3] = colour


def thick_line(img, w, h, pts, width, colour, to_px):
    r = width / 2
    for k in range(len(pts) - 1):
        (ax, ay), (bx, by) = pts[k], pts[k + 1]
        dx, dy = bx - ax, by - ay
        ln = math.hypot(dx, dy) or 1.0
        nx, ny = -dy / ln * r, dx / ln * r
        quad = [(ax + nx, ay + ny), (bx + nx, by + ny), (bx - nx, by - ny), (ax - nx, ay - ny), (ax + nx, ay + ny)]
        fill_polygon(img, w, h, [quad], colour, to_px)
    for (cx, cy) in pts:
        disc = [(cx + r * math.cos(t * math.pi / 8), cy + r * math.sin(t * math.pi / 8)) for t in range(17)]
        fill_polygon(img, w, h, [disc], colour, to_px)


PLOT_COLOURS = [(118, 160, 84), (134, 172, 96), (101, 146, 76), (176, 178, 132), (196, 188, 150), (150, 170, 110)]
ROOF_COLOURS = [(160, 72, 52), (138, 64, 50), (112, 108, 104), (176, 98, 70)]
STREET = (92, 92, 96)
BASE = (170, 168, 150)


def area(ring):
    return abs(sum(ring[i][0] * ring[i + 1][1] - ring[i + 1][0] * ring[i][1] for i in range(len(ring) - 1))) / 2


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    check_krovak()
    db = sqlite3.connect(sys.argv[1])
    out = sys.argv[2]
    os.makedirs(out, exist_ok=True)

    # Elevation: assemble the zoom-2 (1 m) tiles, crop to the contents extent.
    (minx, miny, maxx, maxy), = db.execute(
        "select min_x, min_y, max_x, max_y from gpkg_contents where table_name = 'dtm'")
    (sminx, sminy, smaxx, smaxy), = db.execute(
        "select min_x, min_y, max_x, max_y from gpkg_tile_matrix_set where table_name = 'dtm'")
    (tw, th, pxs, pys), = db.execute(
        "select tile_width, tile_height, pixel_x_size, pixel_y_size from gpkg_tile_matrix "
        "where table_name = 'dtm' and zoom_level = 2")
    (null,), = db.execute("select data_null from gpkg_2d_gridded_coverage_ancillary where tile_matrix_set_name = 'dtm'")
    w, h = int(round((maxx - minx) / pxs)), int(round((maxy - miny) / pys))
    c0, r0 = int(round((minx - sminx) / pxs)), int(round((smaxy - maxy) / pys))
    elev = [[None] * w for _ in range(h)]
    for col, row, blob, tid in db.execute("select tile_column, tile_row, tile_data, id from dtm where zoom_level = 2"):
        scale, offset = db.execute("select scale, offset from gpkg_2d_gridded_tile_ancillary where tpudt_id = ?",
                                   (tid,)).fetchone()
        bw, bh, vals = tiff_float32(blob)
        for j in range(bh):
            gj = row * th + j - r0
            if not 0 <= gj < h:
                continue
            for i in range(bw):
                gi = col * tw + i - c0
                v = vals[j * bw + i]
                if 0 <= gi < w and v > null * 0.5 and math.isfinite(v):
                    elev[gj][gi] = v * scale + offset
    missing = sum(v is None for r in elev for v in r)
    # Fill any no-data pixel from its row neighbours (none are expected inside the extent).
    for r in elev:
        for i in range(w):
            if r[i] is None:
                r[i] = next((r[k] for d in range(1, w) for k in (i - d, i + d) if 0 <= k < w and r[k] is not None), 0.0)
    lo = min(min(r) for r in elev)
    hi = max(max(r) for r in elev)
    # Heights are quantised to 1 cm (below the DEM's own noise) and stored at
    # 16 PNG units per cm, so the range is 65535 / 1600 = 40.96 m from a
    # round base: exact, and the zero low bits let the PNG compress well.
    lo_m = math.floor(lo)
    hi_m = lo_m + 65535 / 1600
    if hi > hi_m:
        sys.exit('terrain spans more than 40.96 m')
    rows16 = [b''.join(struct.pack('>H', 16 * int(round((v - lo_m) * 100))) for v in r) for r in elev]
    png(os.path.join(out, 'heightmap.png'), w, h, rows16, 16, 0)

    # Local frame: EPSG:5514 minus the heightmap's south-west corner.
    def local(p):
        e, n = mercator_to_5514(*p)
        return (round(e - minx, 3), round(n - miny, 3))

    def to_px(p):
        return (p[0] / pxs, (maxy - miny - p[1]) / pys)

    img = [bytearray(BASE * w) for _ in range(h)]
    for pid, blob in db.execute('select ID, geom from plots order by fid'):
        colour = PLOT_COLOURS[zlib.crc32(str(pid).encode()) % len(PLOT_COLOURS)]
        for rings in polygons_of(gpkg_geometry(blob)):
            fill_polygon(img, w, h, [[local(p) for p in r] for r in rings], bytes(colour), to_px)
    for (blob,) in db.execute('select geom from streets order by fid'):
        for line in lines_of(gpkg_geometry(blob)):
            thick_line(img, w, h, [local(p) for p in line], 8.0, bytes(STREET), to_px)
    features = []
    for uid, blob in db.execute('select uID, geom from buildings order by fid'):
        polys = [[[local(p) for p in r] for r in rings] for rings in polygons_of(gpkg_geometry(blob))]
        colour = ROOF_COLOURS[zlib.crc32(str(uid).encode()) % len(ROOF_COLOURS)]
        a = 0.0
        for rings in polys:
            fill_polygon(img, w, h, rings, bytes(colour), to_px)
            a += area(rings[0]) - sum(area(r) for r in rings[1:])
        floors = 2 + min(5, int(math.sqrt(a) / 8))
        height = round(3.2 * floors + 1.0, 2)
        geom = ({'type': 'Polygon', 'coordinates': polys[0]} if len(polys) == 1
                else {'type': 'MultiPolygon', 'coordinates': polys})
        features.append({'type': 'Feature', 'properties': {'uID': uid, 'height': height, 'floors': floors,
                                                           'area_m2': round(a, 1)}, 'geometry': geom})
    png(os.path.join(out, 'texture.png'), w, h, [bytes(r) for r in img], 8, 2)
    with open(os.path.join(out, 'buildings.geojson'), 'w') as f:
        json.dump({'type': 'FeatureCollection', 'features': features}, f, separators=(',', ':'))
        f.write('\n')
    meta = {
        'description': 'Prague-Bubenec terrain from momepy 0.11.0 bubenec.gpkg; see fixtures/SOURCES.md',
        'crs': 'EPSG:5514 minus origin',
        'origin_epsg5514': [minx, miny],
        'extent': [0.0, 0.0, (maxx - minx), (maxy - miny)],
        'height_range': [lo_m, hi_m],
        'heightmap_size': [w, h],
    }
    with open(os.path.join(out, 'terrain.json'), 'w') as f:
        json.dump(meta, f, indent=2)
        f.write('\n')
    xs = [p[0] for ft in features for poly in ([ft['geometry']['coordinates']] if ft['geometry']['type'] == 'Polygon'
                                              else ft['geometry']['coordinates']) for r in poly for p in r]
    ys = [p[1] for ft in features for poly in ([ft['geometry']['coordinates']] if ft['geometry']['type'] == 'Polygon'
                                              else ft['geometry']['coordinates']) for r in poly for p in r]
    print('heightmap %dx%d, %.2f..%.2f m (stored range %.1f..%.1f), %d no-data pixels filled' % (w, h, lo, hi, lo_m, hi_m, missing))
    print('%d buildings, x %.1f..%.1f, y %.1f..%.1f (heightmap 0..%g x 0..%g)' % (len(features), min(xs), max(xs), min(ys), max(ys), maxx - minx, maxy - miny))


if __name__ == '__main__':
    main()
