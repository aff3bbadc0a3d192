"""A minimal netCDF-3 classic (CDF-1 and CDF-2) reader and CDF-1 writer.

Python 3 standard library only. Enough for the fixture conversions: fixed-size
variables of any classic type, attributes, no record (unlimited) variables in
the writer. Format: the NetCDF Classic Format Specification (Unidata).
"""
import struct

TYPES = {1: ('b', 1), 2: ('c', 1), 3: ('h', 2), 4: ('i', 4), 5: ('f', 4), 6: ('d', 8)}
NC_DIMENSION, NC_VARIABLE, NC_ATTRIBUTE = 10, 11, 12


class Reader:
    def __init__(self, data):
        if data[:3] != b'CDF' or data[3] not in (1, 2):
            raise ValueError('not a netCDF-3 classic file')
        self.data = data
        self.version = data[3]
        self.pos = 4
        self.numrecs = self.int()
        self.dims = []  # (name, length)
        tag, n = self.int(), self.int()
        for _ in range(n):
            self.dims.append((self.name(), self.int()))
        self.attrs = self.attr_list()
        self.vars = {}  # name -> dict(dims, attrs, type, vsize, begin)
        tag, n = self.int(), self.int()
        for _ in range(n):
            name = self.name()
            nd = self.int()
            dimids = [self.int() for _ in range(nd)]
            attrs = self.attr_list()
            t = self.int()
            vsize = self.int()
            begin = self.int() if self.version == 1 else self.int64()
            self.vars[name] = dict(dims=[self.dims[i][0] for i in dimids],
                                   shape=[self.dims[i][1] for i in dimids],
                                   attrs=attrs, type=t, begin=begin)

    def int(self):
        v = struct.unpack_from('>i', self.data, self.pos)[0]
        self.pos += 4
        return v

    def int64(self):
        v = struct.unpack_from('>q', self.data, self.pos)[0]
        self.pos += 8
        return v

    def name(self):
        n = self.int()
        s = self.data[self.pos:self.pos + n].decode('utf-8')
        self.pos += (n + 3) // 4 * 4
        return s

    def attr_list(self):
        tag, n = self.int(), self.int()
        out = {}
        for _ in range(n):
            name = self.name()
            t = self.int()
            cnt = self.int()
            code, size = TYPES[t]
            raw = self.data[self.pos:self.pos + cnt * size]
            self.pos += (cnt * size + 3) // 4 * 4
            if t == 2:
                out[name] = (t, raw.rstrip(b'\0').decode('latin-1'))
            else:
                out[name] = (t, list(struct.unpack('>%d%s' % (cnt, code), raw)))
        return out

    def read(self, name):
        v = self.vars[name]
        code, size = TYPES[v['type']]
        n = 1
        for s in v['shape']:
            n *= s
        if code == 'c':
            return self.data[v['begin']:v['begin'] + n]
        return list(struct.unpack_from('>%d%s' % (n, code), self.data, v['begin']))


def _name(s):
    b = s.encode('utf-8')
    return struct.pack('>i', len(b)) + b + b'\0' * ((4 - len(b) % 4) % 4)


def _attrs(attrs):
    if not attrs:
        return struct.pack('>ii', 0, 0)
    out = struct.pack('>ii', NC_ATTRIBUTE, len(attrs))
    for name, (t, val) in attrs.items():
        code, size = TYPES[t]
        if t == 2:
            raw = val.encode('latin-1')
            cnt = len(raw)
        else:
            cnt = len(val)
            raw = struct.pack('>%d%s' % (cnt, code), *val)
        out += _name(name) + struct.pack('>ii', t, cnt) + raw + b'\0' * ((4 - len(raw) % 4) % 4)
    return out


def write(path, dims, attrs, variables):
    """dims: [(name, length)]; variables: [(name, [dim names], type, attrs, flat values)]."""
    dim_index = {n: i for i, (n, _) in enumerate(dims)}
    dim_len = dict(dims)
    head = b'CDF\x01' + struct.pack('>i', 0)
    head += struct.pack('>ii', NC_DIMENSION, len(dims)) + b''.join(_name(n) + struct.pack('>i', l) for n, l in dims)
    head += _attrs(attrs)

    def var_headers(begins):
        out = struct.pack('>ii', NC_VARIABLE, len(variables))
        for (name, vdims, t, vattrs, vals), begin in zip(variables, begins):
            code, size = TYPES[t]
            n = 1
            for d in vdims:
                n *= dim_len[d]
            vsize = (n * size + 3) // 4 * 4
            out += _name(name) + struct.pack('>i', len(vdims)) + b''.join(struct.pack('>i', dim_index[d]) for d in vdims)
            out += _attrs(vattrs) + struct.pack('>iii', t, vsize, begin)
        return out

    bodies = []
    for name, vdims, t, vattrs, vals in variables:
        code, size = TYPES[t]
        raw = struct.pack('>%d%s' % (len(vals), code), *vals)
        bodies.append(raw + b'\0' * ((4 - len(raw) % 4) % 4))
    start = len(head) + len(var_headers([0] * len(variables)))
    begins = []
    for b in bodies:
        begins.append(start)
        start += len(b)
    with open(path, 'wb') as f:
        f.write(head + var_headers(begins) + b''.join(bodies))
