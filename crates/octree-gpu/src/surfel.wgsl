// Surfels of a shell, drawn with a depth test: one instance per boundary
// leaf (`Surfel` in surfels.rs), points relative to the eye in world units.
//
// Shapes (`view.eye.w`): 0 = the leaf's cell as a cube (its three faces that
// face the eye, 18 vertices); 1 = a square across the leaf's normal, as wide
// as the cell; 2 = a disc across the normal circumscribing that square (6
// vertices each). The depth buffer holds near / z (reversed z, infinite far
// plane), compared with greater.

struct View {
    // xyz: the camera's right; w: 1 / (tan_half * aspect).
    right: vec4<f32>,
    // xyz: the camera's up (orthogonal to the view); w: 1 / tan_half.
    up: vec4<f32>,
    // xyz: the view direction; w: the near distance.
    forward: vec4<f32>,
    // xyz: the eye relative to the surfels' origin; w: the shape.
    eye: vec4<f32>,
    // xyz: unit direction towards light k; w: its intensity.
    lights: array<vec4<f32>, 4>,
    // x: ambient; y: number of lights.
    params: vec4<f32>,
}

struct Surfel {
    // Cell centre relative to the surfels' origin, world units.
    centre: vec3<f32>,
    // Half the cell's edge, world units.
    half: f32,
    // Unit normal, three 10-bit signed fields (x low).
    normal: u32,
    // RGB8 (r low): the final colour when flags bit 0 is set, else the base
    // colour to light with the cube face's normal.
    rgb: u32,
    // Leaf index.
    id: u32,
    // Bit 0: rgb is final. Bits 8..16: the surface channel's offset code
    // (0: no plane).
    flags: u32,
}

@group(0) @binding(0) var<uniform> view: View;
@group(0) @binding(1) var<storage, read> surfels: array<Surfel>;

struct VOut {
    @builtin(position) pos: vec4<f32>,
    // The point relative to the eye.
    @location(0) q: vec3<f32>,
    @location(1) @interpolate(flat) inst: u32,
    // The cube face's outward normal (cube shape; zero otherwise).
    @location(2) @interpolate(flat) face: vec3<f32>,
}

fn decode_normal(p: u32) -> vec3<f32> {
    let x = f32((i32(p << 22u)) >> 22u);
    let y = f32((i32(p << 12u)) >> 22u);
    let z = f32((i32(p << 2u)) >> 22u);
    return normalize(vec3<f32>(x, y, z));
}

fn project(q: vec3<f32>) -> vec4<f32> {
    let x = dot(q, view.right.xyz) * view.right.w;
    let y = dot(q, view.up.xyz) * view.up.w;
    let z = dot(q, view.forward.xyz);
    return vec4<f32>(x, y, view.forward.w, z);
}

@vertex
fn vs(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> VOut {
    let s = surfels[ii];
    let rel = s.centre - view.eye.xyz;
    // Quad corners of the two triangles (0, 1, 2), (0, 2, 3).
    let k = vi % 6u;
    var cu = -1.0;
    if k == 1u || k == 2u || k == 4u {
        cu = 1.0;
    }
    var cv = -1.0;
    if k == 2u || k == 4u || k == 5u {
        cv = 1.0;
    }
    var out: VOut;
    out.inst = ii;
    out.face = vec3<f32>(0.0);
    var q: vec3<f32>;
    if view.eye.w < 0.5 {
        let a = vi / 6u;
        var off = vec3<f32>(0.0);
        var sgn = 1.0;
        if rel[a] > 0.0 {
            sgn = -1.0;
        }
        off[a] = sgn * s.half;
        off[(a + 1u) % 3u] = cu * s.half;
        off[(a + 2u) % 3u] = cv * s.half;
        var f = vec3<f32>(0.0);
        f[a] = sgn;
        out.face = f;
        q = rel + off;
    } else {
        let n = decode_normal(s.normal);
        var t1 = cross(n, vec3<f32>(1.0, 0.0, 0.0));
        if abs(n.x) > 0.8 {
            t1 = cross(n, vec3<f32>(0.0, 1.0, 0.0));
        }
        t1 = normalize(t1);
        let t2 = cross(n, t1);
        var r = s.half;
        if view.eye.w > 1.5 {
            r = s.half * 1.41421356;
        }
        // On the surface channel's plane where the leaf has one.
        let code = (s.flags >> 8u) & 255u;
        var d = 0.0;
        if code != 0u {
            d = (f32(code - 1u) / 127.0 - 1.0) * 0.8660254 * 2.0 * s.half;
        }
        q = rel + n * d + (cu * t1 + cv * t2) * r;
    }
    out.q = q;
    out.pos = project(q);
    return out;
}

struct FOut {
    @location(0) colour: vec4<f32>,
    @location(1) id: u32,
    @location(2) t: f32,
}

struct FOutDepth {
    @location(0) colour: vec4<f32>,
    @location(1) id: u32,
    @location(2) t: f32,
    @builtin(frag_depth) depth: f32,
}

fn unpack_rgb(c: u32) -> vec3<f32> {
    return vec3<f32>(f32(c & 255u), f32((c >> 8u) & 255u), f32((c >> 16u) & 255u));
}

fn colour_of(s: Surfel, face: vec3<f32>) -> vec4<f32> {
    let base = unpack_rgb(s.rgb);
    if (s.flags & 1u) != 0u {
        return vec4<f32>(base / 255.0, 1.0);
    }
    // Lambert plus ambient from the face, as the CPU renderer lights a leaf
    // without a stored normal.
    var i = view.params.x;
    let n_lights = u32(view.params.y);
    for (var k = 0u; k < n_lights; k++) {
        let l = view.lights[k];
        let c = dot(face, l.xyz);
        if c > 0.0 {
            i += l.w * c;
        }
    }
    i = clamp(i, 0.0, 1.0);
    return vec4<f32>(clamp(round(base * i), vec3<f32>(0.0), vec3<f32>(255.0)) / 255.0, 1.0);
}

@fragment
fn fs(v: VOut) -> FOut {
    let s = surfels[v.inst];
    if view.eye.w > 1.5 {
        // The disc: the corners' (cu, cv) interpolate linearly over the quad.
        let n = decode_normal(s.normal);
        let rel = s.centre - view.eye.xyz;
        var t1 = cross(n, vec3<f32>(1.0, 0.0, 0.0));
        if abs(n.x) > 0.8 {
            t1 = cross(n, vec3<f32>(0.0, 1.0, 0.0));
        }
        t1 = normalize(t1);
        let t2 = cross(n, t1);
        let w = v.q - rel;
        let r = s.half * 1.41421356;
        let a = dot(w, t1);
        let b = dot(w, t2);
        if a * a + b * b > r * r {
            discard;
        }
    }
    var out: FOut;
    out.colour = colour_of(s, v.face);
    out.id = s.id;
    out.t = length(v.q);
    return out;
}

// The cube shape with the surface channel: the hit moves from the cell's
// entry onto the leaf's plane, as the CPU renderer's refinement does: at the
// entry when the ray enters on the solid side, at the plane's crossing when
// that lies inside the cell, else no hit here (the nearest other fragment
// wins, as the CPU walk goes on behind a rejected leaf).
@fragment
fn fs_surface(v: VOut) -> FOutDepth {
    let s = surfels[v.inst];
    let t_in = length(v.q);
    let dir = v.q / t_in;
    var t_hit = t_in;
    let code = (s.flags >> 8u) & 255u;
    if code != 0u {
        let rel = s.centre - view.eye.xyz;
        let n = decode_normal(s.normal);
        let d = (f32(code - 1u) / 127.0 - 1.0) * 0.8660254 * 2.0 * s.half;
        let side = dot(n, v.q - rel) - d;
        if side > 0.0 {
            let den = dot(n, dir);
            if den >= 0.0 {
                discard;
            }
            t_hit = t_in - side / den;
            var t_out = 3.4e38;
            for (var a = 0u; a < 3u; a++) {
                if dir[a] != 0.0 {
                    var far = rel[a] - s.half;
                    if dir[a] > 0.0 {
                        far = rel[a] + s.half;
                    }
                    t_out = min(t_out, far / dir[a]);
                }
            }
            if t_hit > t_out {
                discard;
            }
        }
    }
    var out: FOutDepth;
    out.colour = colour_of(s, v.face);
    out.id = s.id;
    out.t = t_hit;
    out.depth = view.forward.w / (t_hit * dot(dir, view.forward.xyz));
    return out;
}
