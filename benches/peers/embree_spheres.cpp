// embree_spheres.cpp: the Embree 3 side of the peer benchmark's second scene
// (issue 29): seeded random spheres (benches/peers/spheres.py writes them, one
// `x y z r` line each), traced as Embree's own sphere primitive
// (RTC_GEOMETRY_TYPE_SPHERE_POINT, an exact ray-sphere test in float) from the
// spheres view below: one primary ray per pixel centre with rtcIntersect1,
// rtcIntersect8 (4x2 pixel packets) and rtcIntersect16 (4x4), each at every
// thread count asked, timed and shaded as embree_iso.cpp does (ray
// generation, tracing, a two-light Lambert shade from the geometric normal,
// the depth store).
//
// With --reference OUT it instead writes the exact depth of every 4th pixel
// in x and y (the reference of depth_error.cpp): each ray against every
// sphere in double precision, the nearest entry at t >= 0.
//
// Prints one JSON line per (mode, threads) frame. With --depth-out P,
// writes each frame's depth to P-<mode>-t<threads>.f32.
//
// Built by benches/peers/run:
//   g++ -O2 -march=native -ffp-contract=off -std=c++17 embree_spheres.cpp -lembree3 -pthread
// Usage: embree_spheres --spheres spheres.txt --width 1600 --height 1200 --threads 1,2 [--depth-out PREFIX]
//        embree_spheres --spheres spheres.txt --width 1600 --height 1200 --reference ref.f32
#include <embree3/rtcore.h>

#include "embree_common.h"

using namespace peers;

namespace {

struct Ball { double c[3], r; };

std::vector<Ball> read_spheres(const std::string& path) {
    FILE* f = std::fopen(path.c_str(), "r");
    if (!f) { std::fprintf(stderr, "cannot read %s\n", path.c_str()); std::exit(1); }
    std::vector<Ball> v;
    Ball b;
    while (std::fscanf(f, "%lf %lf %lf %lf", &b.c[0], &b.c[1], &b.c[2], &b.r) == 4) v.push_back(b);
    std::fclose(f);
    if (v.empty()) { std::fprintf(stderr, "%s: no spheres\n", path.c_str()); std::exit(1); }
    return v;
}

// The view of the spheres scene (spheres.py writes the same camera).
Camera spheres_camera(int w, int h) {
    return Camera({1.5, -0.6, 1.25}, {0.5, 0.5, 0.5}, {0.0, 0.0, 1.0}, 45.0, w, h);
}

// The nearest entry t >= 0 of the ray (o, d), d a unit vector, into any
// ball, in double: the smaller root of |o + t d - c|^2 = r^2 (the larger when
// the origin is inside). MISS when none.
float exact_hit(const std::vector<Ball>& balls, V3 o, V3 d) {
    double best = INFINITY;
    for (const Ball& b : balls) {
        double ox = o.x - b.c[0], oy = o.y - b.c[1], oz = o.z - b.c[2];
        double half_b = ox * d.x + oy * d.y + oz * d.z;
        double c = ox * ox + oy * oy + oz * oz - b.r * b.r;
        double disc = half_b * half_b - c;
        if (disc < 0) continue;
        double s = std::sqrt(disc);
        double t = -half_b - s;
        if (t < 0) t = -half_b + s;
        if (t >= 0 && t < best) best = t;
    }
    return best == INFINITY ? MISS : float(best);
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<Ball> balls = read_spheres(flag(argc, argv, "--spheres", "spheres.txt"));
    int w = std::atoi(flag(argc, argv, "--width", "1600"));
    int h = std::atoi(flag(argc, argv, "--height", "1200"));
    Camera cam = spheres_camera(w, h);
    std::string reference = flag(argc, argv, "--reference", "");
    if (!reference.empty()) {
        int rw = w / 4, rh = h / 4;
        std::vector<float> depth(size_t(rw) * rh);
        unsigned hw = std::max(1u, std::thread::hardware_concurrency());
        double a = now();
        parallel_rows(rh, 1, int(hw), [&](int y0, int y1) {
            for (int j = y0; j < y1; ++j)
                for (int i = 0; i < rw; ++i) depth[size_t(j) * rw + i] = exact_hit(balls, cam.eye, cam.dir(4 * i, 4 * j));
        });
        uint64_t hits = 0;
        for (float t : depth) hits += t != MISS;
        write_depth(reference, depth);
        std::printf("{\"renderer\":\"reference\",\"spheres\":%zu,\"width\":%d,\"height\":%d,\"rays\":%zu,\"hits\":%llu,"
                    "\"trace_seconds\":%.3f}\n",
                    balls.size(), rw, rh, depth.size(), (unsigned long long)hits, now() - a);
        return 0;
    }
    std::vector<int> thread_counts = int_list(flag(argc, argv, "--threads", "1,2"));
    std::string depth_out = flag(argc, argv, "--depth-out", "");

    double t0 = now();
    std::vector<float> points;  // x, y, z, r per sphere (RTC_FORMAT_FLOAT4)
    for (const Ball& b : balls)
        for (double v : {b.c[0], b.c[1], b.c[2], b.r}) points.push_back(float(v));
    RTCDevice dev = rtcNewDevice(nullptr);
    if (!dev) { std::fprintf(stderr, "rtcNewDevice failed\n"); return 1; }
    RTCScene scene = rtcNewScene(dev);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
    RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_SPHERE_POINT);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, points.data(), 0, 4 * sizeof(float),
                               balls.size());
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene);
    if (rtcGetDeviceError(dev) != RTC_ERROR_NONE) { std::fprintf(stderr, "Embree error %d\n", rtcGetDeviceError(dev)); return 1; }
    double t1 = now();

    frames(scene, cam, w, h, thread_counts, depth_out, [&](const char* mode, int threads, double s, const Frame& f) {
        std::printf("{\"renderer\":\"embree\",\"mode\":\"%s\",\"threads\":%d,\"spheres\":%zu,\"width\":%d,"
                    "\"height\":%d,\"seconds\":%.6f,\"hits\":%llu,\"grey_sum\":%llu,\"bvh_seconds\":%.3f}\n",
                    mode, threads, balls.size(), w, h, s, (unsigned long long)f.hits(),
                    (unsigned long long)grey_sum(f), t1 - t0);
    });
    rtcReleaseScene(scene);
    rtcReleaseDevice(dev);
}
