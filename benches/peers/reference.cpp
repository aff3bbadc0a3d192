// reference.cpp: the depth reference of the peer benchmark (issues 12, 13).
//
// For the pixels (4i, 4j) of the W x H frame of the iso512 view (400 x 300
// rays at 1600 x 1200), the first point along the pixel-centre ray where the
// trilinear interpolant of the n^3 blobs samples exceeds 0.4: marched from
// the ray's entry into the sample lattice [0, (n-1)/n]^3 in steps of 1/16 of
// a sample spacing, the first step above the isovalue bisected in double
// (60 halvings). Bricks of 8^3 cells whose samples are all <= 0.4 hold no
// such point (a trilinear interpolant is bounded by its corners) and are
// stepped over on the same lattice of steps, so skipping changes no result.
// The interpolant is the one Octant's Isosurface uses (a + (b - a) t).
//
// Writes the (W/4) x (H/4) distances as a depth file (f32 LE, +inf miss) and
// prints one JSON line. Built by benches/peers/run:
//   g++ -O2 -march=native -ffp-contract=off -std=c++17 reference.cpp -pthread
// Usage: reference --n 512 --width 1600 --height 1200 --threads 2 --out ref.f32
#include "common.h"

using namespace peers;

namespace {

constexpr int BRICK = 8;
constexpr int STEPS_PER_VOXEL = 16;

struct Field {
    const Samples& s;
    int n, nb;
    std::vector<float> brick_max;  // max sample of each brick's closed box

    explicit Field(const Samples& s_) : s(s_), n(s_.n), nb((s_.n - 1 + BRICK - 1) / BRICK) {
        brick_max.assign(size_t(nb) * nb * nb, -std::numeric_limits<float>::infinity());
        for (int k = 0; k < n; ++k)
            for (int j = 0; j < n; ++j)
                for (int i = 0; i < n; ++i) {
                    float v = s.at(i, j, k);
                    // A sample on a brick face belongs to both bricks.
                    for (int bk : {k / BRICK, (k - 1) / BRICK})
                        for (int bj : {j / BRICK, (j - 1) / BRICK})
                            for (int bi : {i / BRICK, (i - 1) / BRICK}) {
                                if (bi < 0 || bj < 0 || bk < 0 || bi >= nb || bj >= nb || bk >= nb) continue;
                                float& m = brick_max[(size_t(bk) * nb + bj) * nb + bi];
                                m = std::max(m, v);
                            }
                }
    }

    // Trilinear interpolant at grid coordinates u (clamped), as field.rs.
    double interp(const double u[3]) const {
        int c[3];
        double t[3];
        for (int a = 0; a < 3; ++a) {
            double x = std::clamp(u[a], 0.0, double(n - 1));
            c[a] = std::min(int(std::floor(x)), n - 2);
            t[a] = x - c[a];
        }
        auto at = [&](int dx, int dy, int dz) { return double(s.at(c[0] + dx, c[1] + dy, c[2] + dz)); };
        auto lerp = [](double a, double b, double t) { return a + (b - a) * t; };
        double x00 = lerp(at(0, 0, 0), at(1, 0, 0), t[0]);
        double x10 = lerp(at(0, 1, 0), at(1, 1, 0), t[0]);
        double x01 = lerp(at(0, 0, 1), at(1, 0, 1), t[0]);
        double x11 = lerp(at(0, 1, 1), at(1, 1, 1), t[0]);
        return lerp(lerp(x00, x10, t[1]), lerp(x01, x11, t[1]), t[2]);
    }

    // Distance along the unit world ray o + t d to the first crossing, or
    // +inf. Works in grid units (world * n) and converts back.
    double first_crossing(V3 ow, V3 dw) const {
        const double o[3] = {ow.x * n, ow.y * n, ow.z * n}, d[3] = {dw.x * n, dw.y * n, dw.z * n};
        double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();  // world t
        for (int a = 0; a < 3; ++a) {
            if (d[a] == 0.0) {
                if (o[a] < 0 || o[a] > n - 1) return INFINITY;
                continue;
            }
            double x = (0.0 - o[a]) / d[a], y = (double(n - 1) - o[a]) / d[a];
            if (x > y) std::swap(x, y);
            t0 = std::max(t0, x);
            t1 = std::min(t1, y);
        }
        if (!(t0 <= t1)) return INFINITY;
        const double dt = 1.0 / (double(n) * STEPS_PER_VOXEL);  // world units: d is n grid units long
        auto point = [&](double t, double u[3]) {
            for (int a = 0; a < 3; ++a) u[a] = o[a] + t * d[a];
        };
        auto value = [&](double t) {
            double u[3];
            point(t, u);
            return interp(u);
        };
        const int64_t kmax = int64_t(std::floor((t1 - t0) / dt));
        for (int64_t k = 0; k <= kmax;) {
            double t = t0 + double(k) * dt, u[3];
            point(t, u);
            int b[3];
            for (int a = 0; a < 3; ++a)
                b[a] = std::clamp(int(std::floor(std::clamp(u[a], 0.0, double(n - 1)))), 0, n - 2) / BRICK;
            if (brick_max[(size_t(b[2]) * nb + b[1]) * nb + b[0]] <= ISO) {
                // Leave the brick: the first lattice step beyond its exit.
                double exit = t1;
                for (int a = 0; a < 3; ++a) {
                    if (d[a] == 0.0) continue;
                    double face = d[a] > 0 ? double(std::min((b[a] + 1) * BRICK, n - 1)) : double(b[a] * BRICK);
                    exit = std::min(exit, (face - o[a]) / d[a]);
                }
                int64_t k2 = int64_t(std::floor((exit - t0) / dt)) + 1;
                k = std::max(k + 1, k2);
                continue;
            }
            if (interp(u) > ISO) {
                if (k == 0) return t0;  // entered inside (does not happen: the border is empty)
                double lo = t - dt, hi = t;  // f(lo) <= iso < f(hi)
                for (int it = 0; it < 60; ++it) {
                    double mid = 0.5 * (lo + hi);
                    (value(mid) > ISO ? hi : lo) = mid;
                }
                return hi;
            }
            ++k;
        }
        return INFINITY;
    }
};

}  // namespace

int main(int argc, char** argv) {
    int n = std::atoi(flag(argc, argv, "--n", "512"));
    int w = std::atoi(flag(argc, argv, "--width", "1600"));
    int h = std::atoi(flag(argc, argv, "--height", "1200"));
    int threads = std::atoi(flag(argc, argv, "--threads", "2"));
    std::string out = flag(argc, argv, "--out", "reference.f32");
    double t_start = now();
    Samples s = make_samples(n, threads);
    Field field(s);
    double t_field = now();
    Camera cam = scene_camera(w, h);
    int rw = w / 4, rh = h / 4;
    std::vector<float> depth(size_t(rw) * rh, MISS);
    parallel_rows(rh, 1, threads, [&](int y0, int y1) {
        for (int j = y0; j < y1; ++j)
            for (int i = 0; i < rw; ++i)
                depth[size_t(j) * rw + i] = float(field.first_crossing(cam.eye, cam.dir(4 * i, 4 * j)));
    });
    double t_end = now();
    write_depth(out, depth);
    uint64_t hits = 0;
    for (float d : depth) hits += d != MISS;
    std::printf("{\"renderer\":\"reference\",\"n\":%d,\"width\":%d,\"height\":%d,\"rays\":%zu,\"hits\":%llu,"
                "\"field_seconds\":%.3f,\"trace_seconds\":%.3f}\n",
                n, rw, rh, depth.size(), (unsigned long long)hits, t_field - t_start, t_end - t_field);
}
