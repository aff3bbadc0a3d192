// embree_iso.cpp: the Embree 3 side of the peer benchmark (issue 12).
//
// Samples the blobs field on n^3 points exactly as Octant does (common.h),
// meshes the trilinear field's isosurface f = 0.4 by surface nets (one
// vertex per cell whose corners change sign, at the mean of the crossings on
// its edges; one quad per sample edge that changes sign, joining the four
// cells around it, split into two triangles), builds a static Embree scene of
// high build quality over the shared vertex and index arrays, and renders the
// iso512 view: one primary ray per pixel centre, with rtcIntersect1, and with
// rtcIntersect8 (4x2 pixel packets) and rtcIntersect16 (4x4), each at every
// thread count asked. Timed per frame: ray generation, tracing, a two-light
// Lambert shade from the geometric normal and the depth store. Rows are
// handed out in chunks of 4 to std::threads (the calling thread included).
//
// Prints one JSON line per (mode, threads) frame, with the mesh's bytes
// (vertices + indices) and the bytes Embree itself holds after the commit
// (its memory monitor callback: the BVH and its bookkeeping). With
// --depth-out P, writes each frame's depth (f32 LE, +inf miss, as `octree
// render --depth-out`) to P-<mode>-t<threads>.f32.
//
// Built by benches/peers/run:
//   g++ -O2 -march=native -ffp-contract=off -std=c++17 embree_iso.cpp -lembree3 -pthread
// Usage: embree_iso --n 512 --width 1600 --height 1200 --threads 1,2 [--depth-out PREFIX]
#include <embree3/rtcore.h>

#include <algorithm>

#include "embree_common.h"

using namespace peers;

namespace {

struct Mesh {
    std::vector<float> vertices;   // x, y, z per vertex, plus one float of padding (Embree reads 16 bytes)
    std::vector<uint32_t> indices; // 3 per triangle
    size_t n_vertices() const { return (vertices.size() - 1) / 3; }
    size_t n_triangles() const { return indices.size() / 3; }
};

// Surface nets over the cells of the sample grid, two z-layers of cell
// vertex indices at a time.
Mesh surface_nets(const Samples& s) {
    const int n = s.n, m = n - 1;  // m cells per axis
    Mesh mesh;
    const uint32_t NONE = UINT32_MAX;
    std::vector<uint32_t> prev(size_t(m) * m, NONE), cur(size_t(m) * m, NONE);
    auto inside = [&](int i, int j, int k) { return double(s.at(i, j, k)) > ISO; };
    auto quad = [&](uint32_t a, uint32_t b, uint32_t c, uint32_t d, bool flip) {
        if (flip) std::swap(b, d);
        mesh.indices.insert(mesh.indices.end(), {a, b, c, a, c, d});
    };
    for (int k = 0; k < m; ++k) {
        std::fill(cur.begin(), cur.end(), NONE);
        for (int j = 0; j < m; ++j)
            for (int i = 0; i < m; ++i) {
                double v[8];
                int mask = 0;
                for (int c = 0; c < 8; ++c) {
                    v[c] = s.at(i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2));
                    mask |= (v[c] > ISO) << c;
                }
                if (mask == 0 || mask == 255) continue;
                double p[3] = {0, 0, 0};
                int crossings = 0;
                for (int a = 0; a < 3; ++a)
                    for (int c = 0; c < 8; ++c) {
                        if (c & (1 << a)) continue;
                        int e = c | (1 << a);
                        if (((mask >> c) & 1) == ((mask >> e) & 1)) continue;
                        double t = (ISO - v[c]) / (v[e] - v[c]);
                        for (int b = 0; b < 3; ++b) p[b] += ((c >> b) & 1) + (b == a ? t : 0.0);
                        ++crossings;
                    }
                cur[size_t(j) * m + i] = uint32_t(mesh.vertices.size() / 3);
                mesh.vertices.push_back(float((i + p[0] / crossings) / n));
                mesh.vertices.push_back(float((j + p[1] / crossings) / n));
                mesh.vertices.push_back(float((k + p[2] / crossings) / n));
            }
        auto at = [&](const std::vector<uint32_t>& layer, int i, int j) { return layer[size_t(j) * m + i]; };
        // Edges from sample (i, j, k): along z, the four cells (i-1..i, j-1..j) of layer k;
        // along x and y, cells of layers k-1 and k (sample z = k, so k >= 1).
        for (int j = 1; j < m; ++j)
            for (int i = 1; i < m; ++i) {
                bool in = inside(i, j, k);
                if (in != inside(i, j, k + 1))
                    quad(at(cur, i - 1, j - 1), at(cur, i, j - 1), at(cur, i, j), at(cur, i - 1, j), !in);
            }
        if (k >= 1) {
            for (int j = 1; j < m; ++j)
                for (int i = 0; i < m; ++i) {
                    bool in = inside(i, j, k);
                    if (in != inside(i + 1, j, k))  // x edge: cells (j-1..j, k-1..k), CCW seen from +x
                        quad(at(prev, i, j - 1), at(prev, i, j), at(cur, i, j), at(cur, i, j - 1), !in);
                }
            for (int j = 0; j < m; ++j)
                for (int i = 1; i < m; ++i) {
                    bool in = inside(i, j, k);
                    if (in != inside(i, j + 1, k))  // y edge: cells (k-1..k, i-1..i), CCW seen from +y
                        quad(at(prev, i - 1, j), at(cur, i - 1, j), at(cur, i, j), at(prev, i, j), !in);
                }
        }
        std::swap(prev, cur);
    }
    mesh.vertices.push_back(0.0f);
    return mesh;
}

std::atomic<int64_t> embree_bytes{0}, embree_peak{0};

bool monitor(void*, ssize_t bytes, bool) {
    int64_t now_ = embree_bytes += bytes;
    int64_t p = embree_peak.load();
    while (now_ > p && !embree_peak.compare_exchange_weak(p, now_)) {}
    return true;
}

}  // namespace

int main(int argc, char** argv) {
    int n = std::atoi(flag(argc, argv, "--n", "512"));
    int w = std::atoi(flag(argc, argv, "--width", "1600"));
    int h = std::atoi(flag(argc, argv, "--height", "1200"));
    std::vector<int> thread_counts = int_list(flag(argc, argv, "--threads", "1,2"));
    std::string depth_out = flag(argc, argv, "--depth-out", "");
    unsigned hw = std::max(1u, std::thread::hardware_concurrency());

    double t0 = now();
    Samples s = make_samples(n, int(hw));
    double t1 = now();
    Mesh mesh = surface_nets(s);
    s.v = {};
    s.v.shrink_to_fit();
    double t2 = now();

    RTCDevice dev = rtcNewDevice(nullptr);
    if (!dev) { std::fprintf(stderr, "rtcNewDevice failed\n"); return 1; }
    rtcSetDeviceMemoryMonitorFunction(dev, monitor, nullptr);
    RTCScene scene = rtcNewScene(dev);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_NONE);
    RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(g, RTC_BUILD_QUALITY_HIGH);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, mesh.vertices.data(), 0,
                               3 * sizeof(float), mesh.n_vertices());
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, mesh.indices.data(), 0,
                               3 * sizeof(uint32_t), mesh.n_triangles());
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene);
    if (rtcGetDeviceError(dev) != RTC_ERROR_NONE) { std::fprintf(stderr, "Embree error %d\n", rtcGetDeviceError(dev)); return 1; }
    double t3 = now();
    const size_t mesh_bytes = mesh.n_vertices() * 12 + mesh.n_triangles() * 12;

    Camera cam = scene_camera(w, h);
    frames(scene, cam, w, h, thread_counts, depth_out, [&](const char* mode, int threads, double s, const Frame& f) {
        std::printf("{\"renderer\":\"embree\",\"mode\":\"%s\",\"threads\":%d,\"n\":%d,\"width\":%d,\"height\":%d,"
                    "\"seconds\":%.6f,\"hits\":%llu,\"grey_sum\":%llu,\"vertices\":%zu,\"triangles\":%zu,"
                    "\"mesh_bytes\":%zu,\"embree_bytes\":%lld,\"embree_peak_bytes\":%lld,"
                    "\"sample_seconds\":%.3f,\"mesh_seconds\":%.3f,\"bvh_seconds\":%.3f}\n",
                    mode, threads, n, w, h, s, (unsigned long long)f.hits(), (unsigned long long)grey_sum(f),
                    mesh.n_vertices(), mesh.n_triangles(), mesh_bytes, (long long)embree_bytes.load(),
                    (long long)embree_peak.load(), t1 - t0, t2 - t1, t3 - t2);
    });
    rtcReleaseScene(scene);
    rtcReleaseDevice(dev);
}
