// common.h: what every program of the peer benchmark (benches/peers, issue
// 12) shares: the blobs field sampled exactly as Octant samples it
// (crates/octree-sources/src/blobs.rs), the camera of octree-render
// (crates/octree-render/src/camera.rs), the fixed view of
// fixtures/scenes/iso512.ron, depth files in the format of `octree render
// --depth-out`, a two-light Lambert shade, a row-chunk thread pool and a
// clock.
//
// Header only; included by embree_iso.cpp, openvdb_iso.cpp, reference.cpp
// and depth_error.cpp. Build with -ffp-contract=off: the field and the camera
// must round exactly as the Rust code does (Rust never fuses a*b+c).
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <thread>
#include <vector>

namespace peers {

// ---- the field (blobs.rs) -------------------------------------------------

constexpr double ISO = 0.4;
struct Blob { double c[3], s, a; };
constexpr Blob BLOBS[3] = {
    {{0.32, 0.35, 0.45}, 0.12, 0.9},
    {{0.66, 0.50, 0.62}, 0.14, 0.9},
    {{0.45, 0.72, 0.40}, 0.10, 1.0},
};

// blobs_value, operation for operation (powi(2) is x*x in Rust).
inline double blobs_value(double x, double y, double z) {
    const double PI = M_PI;
    double f = 0.0;
    for (const Blob& b : BLOBS) {
        double dx = x - b.c[0], dy = y - b.c[1], dz = z - b.c[2];
        double d2 = dx * dx + dy * dy + dz * dz;
        f += b.a * std::exp(-d2 / (2.0 * b.s * b.s));
    }
    double h = 0.55 + 0.04 * std::sin(6.0 * PI * x) * std::sin(6.0 * PI * y);
    return f + 0.5 * std::sin(PI * (h - z));
}

// The n^3 samples at (i, j, k) / n, x fastest, the outermost layer set to
// ISO - 1, each computed in double and cast to float (blobs.rs `blobs`).
// Rows in parallel over `threads` threads; the values do not depend on it.
struct Samples {
    int n = 0;
    std::vector<float> v;
    float at(int i, int j, int k) const { return v[(size_t(k) * n + j) * n + i]; }
};

inline Samples make_samples(int n, int threads) {
    Samples s;
    s.n = n;
    s.v.resize(size_t(n) * n * n);
    const double h = 1.0 / double(n);
    std::atomic<int> next{0};
    auto work = [&] {
        for (int z; (z = next++) < n;)
            for (int y = 0; y < n; ++y)
                for (int x = 0; x < n; ++x) {
                    bool edge = x == 0 || y == 0 || z == 0 || x == n - 1 || y == n - 1 || z == n - 1;
                    double f = edge ? ISO - 1.0 : blobs_value(double(x) * h, double(y) * h, double(z) * h);
                    s.v[(size_t(z) * n + y) * n + x] = float(f);
                }
    };
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(work);
    for (auto& t : pool) t.join();
    return s;
}

// ---- the camera (camera.rs) ----------------------------------------------

struct V3 { double x, y, z; };
inline V3 sub(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3 cross(V3 a, V3 b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double length(V3 a) { return std::sqrt(dot(a, a)); }
inline V3 normalise(V3 a) { double l = length(a); return {a.x / l, a.y / l, a.z / l}; }

struct Camera {
    V3 eye, forward, right, up_ortho;
    double tan_half, aspect;
    int width, height;

    Camera(V3 eye_, V3 target, V3 up, double fov_y_deg, int w, int h)
        : eye(eye_), width(w), height(h) {
        forward = normalise(sub(target, eye));
        double ul = length(up);
        V3 up_unit{up.x / ul, up.y / ul, up.z / ul};
        right = normalise(cross(forward, up_unit));
        up_ortho = cross(right, forward);
        tan_half = std::tan(fov_y_deg * (M_PI / 180.0) * 0.5);  // f64::to_radians
        aspect = double(w) / double(h);
    }

    // Unit direction through the centre of pixel (px, py), row 0 at the top.
    V3 dir(int px, int py) const {
        double x = px + 0.5, y = py + 0.5;
        double sx = (x / width * 2.0 - 1.0) * tan_half * aspect;
        double sy = (1.0 - y / height * 2.0) * tan_half;
        V3 d{forward.x + sx * right.x + sy * up_ortho.x,
             forward.y + sx * right.y + sy * up_ortho.y,
             forward.z + sx * right.z + sy * up_ortho.z};
        return normalise(d);
    }
};

// The view of fixtures/scenes/iso512.ron at w x h.
inline Camera scene_camera(int w, int h) {
    return Camera({1.2162, -0.541747, 1.12735}, {0.5, 0.5, 0.32}, {0.0, 0.0, 1.0}, 45.0, w, h);
}

// ---- shading: the scene's two lights and ambient, Lambert, two-sided -----

struct Shade {
    float l[2][3];
    float k[2] = {0.75f, 0.3f};
    float ambient = 0.2f;
    Shade() {
        const double d[2][3] = {{0.5, -0.6, 0.8}, {-0.7, -0.2, 0.3}};
        for (int i = 0; i < 2; ++i) {
            double n = std::sqrt(d[i][0] * d[i][0] + d[i][1] * d[i][1] + d[i][2] * d[i][2]);
            for (int a = 0; a < 3; ++a) l[i][a] = float(d[i][a] / n);
        }
    }
    // Grey level of a hit with (unnormalised) normal n seen along ray
    // direction d; the normal is turned towards the viewer.
    uint8_t operator()(float nx, float ny, float nz, float dx, float dy, float dz) const {
        float inv = 1.0f / std::sqrt(nx * nx + ny * ny + nz * nz);
        if (nx * dx + ny * dy + nz * dz > 0) inv = -inv;
        nx *= inv; ny *= inv; nz *= inv;
        float c = ambient;
        for (int i = 0; i < 2; ++i) c += k[i] * std::max(0.0f, nx * l[i][0] + ny * l[i][1] + nz * l[i][2]);
        return uint8_t(std::min(255.0f, 200.0f * c));
    }
};

// ---- frames, depth files, threads, clock ---------------------------------

constexpr float MISS = std::numeric_limits<float>::infinity();

struct Frame {
    int w, h;
    std::vector<float> depth;   // t per pixel, MISS for none
    std::vector<uint8_t> grey;  // the shaded image (kept so shading is not optimised away)
    Frame(int w_, int h_) : w(w_), h(h_), depth(size_t(w_) * h_, MISS), grey(size_t(w_) * h_, 0) {}
    uint64_t hits() const {
        uint64_t n = 0;
        for (float d : depth) n += d != MISS;
        return n;
    }
};

// Raw little-endian f32, row-major from the top-left (x86 is little-endian).
inline void write_depth(const std::string& path, const std::vector<float>& d) {
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f || std::fwrite(d.data(), 4, d.size(), f) != d.size() || std::fclose(f) != 0) {
        std::fprintf(stderr, "cannot write %s\n", path.c_str());
        std::exit(1);
    }
}

inline std::vector<float> read_depth(const std::string& path, size_t n) {
    std::vector<float> d(n);
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f || std::fread(d.data(), 4, n, f) != n || std::fgetc(f) != EOF) {
        std::fprintf(stderr, "%s: cannot read %zu f32 values (or it has more)\n", path.c_str(), n);
        std::exit(1);
    }
    std::fclose(f);
    return d;
}

// Runs body(y0, y1) over chunks of `rows` rows of an image `h` rows high,
// handed out dynamically to `threads` threads (the caller's thread is one).
template <class F>
void parallel_rows(int h, int rows, int threads, F body) {
    std::atomic<int> next{0};
    auto work = [&] {
        for (int c; (c = next.fetch_add(1)) * rows < h;) body(c * rows, std::min(h, (c + 1) * rows));
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
}

inline double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Minimal flag parsing: --name value.
inline const char* flag(int argc, char** argv, const char* name, const char* def) {
    for (int i = 1; i + 1 < argc; ++i)
        if (std::strcmp(argv[i], name) == 0) return argv[i + 1];
    return def;
}

}  // namespace peers
