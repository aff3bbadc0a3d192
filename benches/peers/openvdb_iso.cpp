// openvdb_iso.cpp: the OpenVDB side of the peer benchmark (issue 12).
//
// Samples the blobs field on n^3 points exactly as Octant does (common.h)
// into a FloatGrid with voxel size 1/n (index (i, j, k) at world (i, j, k)/n,
// the sample's place), storing -f so that the inside is negative as in a
// level set, and turns it into a narrow-band level set of the isosurface
// f = 0.4 with OpenVDB's own tool for that, tools::levelSetRebuild (it
// meshes the isosurface with volumeToMesh and rebuilds a signed distance
// field of that mesh, half-width 3 voxels, voxel 1/n). The dense input grid
// is freed before rendering; the memory reported is the level set's
// memUsage(). Renders the iso512 view with tools::LevelSetRayIntersector
// (its defaults: hierarchical DDA to the voxels of the band, linear search
// for the zero crossing of the trilinear interpolant), one primary ray per
// pixel centre, the hit point, normal and distance from intersectsWS; one
// intersector copy per chunk of rows (it is not thread-safe), rows in chunks
// of 4 over std::threads. Timed per frame: ray generation, tracing, the same
// two-light Lambert shade as the Embree program (from the level set's
// normal) and the depth store.
//
// Prints one JSON line per thread count; with --depth-out P, writes each
// frame's depth (f32 LE, +inf miss, as `octree render --depth-out`) to
// P-t<threads>.f32.
//
// Built by benches/peers/run:
//   g++ -O2 -march=native -ffp-contract=off -std=c++17 openvdb_iso.cpp -lopenvdb -ltbb -pthread
// Usage: openvdb_iso --n 512 --width 1600 --height 1200 --threads 1,2 [--depth-out PREFIX]
#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>
#include <openvdb/tools/LevelSetRebuild.h>
#include <openvdb/tools/RayIntersector.h>

#include "common.h"

using namespace peers;

int main(int argc, char** argv) {
    int n = std::atoi(flag(argc, argv, "--n", "512"));
    int w = std::atoi(flag(argc, argv, "--width", "1600"));
    int h = std::atoi(flag(argc, argv, "--height", "1200"));
    std::string threads_arg = flag(argc, argv, "--threads", "1,2");
    std::string depth_out = flag(argc, argv, "--depth-out", "");
    unsigned hw = std::max(1u, std::thread::hardware_concurrency());
    openvdb::initialize();

    double t0 = now();
    Samples s = make_samples(n, int(hw));
    for (float& v : s.v) v = -v;  // inside (f > iso) negative
    double t1 = now();
    openvdb::FloatGrid::Ptr ls;
    {
        auto input = openvdb::FloatGrid::create(float(1.0 - ISO));  // background: outside
        input->setTransform(openvdb::math::Transform::createLinearTransform(1.0 / n));
        openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(
            openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(n - 1)), s.v.data());
        openvdb::tools::copyFromDense(dense, *input, 0.0f);
        s.v = {};
        s.v.shrink_to_fit();
        ls = openvdb::tools::levelSetRebuild(*input, float(-ISO), 3.0f);
    }
    ls->setGridClass(openvdb::GRID_LEVEL_SET);
    double t2 = now();
    const size_t grid_bytes = ls->memUsage();
    const size_t active = ls->activeVoxelCount();

    using Isect = openvdb::tools::LevelSetRayIntersector<openvdb::FloatGrid>;
    const Isect proto(*ls);
    Camera cam = scene_camera(w, h);
    Shade shade;
    for (const char* p = threads_arg.c_str(); *p;) {
        int threads = std::atoi(p);
        while (*p && *p != ',') ++p;
        if (*p) ++p;
        Frame f(w, h);
        double a = now();
        parallel_rows(h, 4, threads, [&](int y0, int y1) {
            Isect isect(proto);
            const openvdb::Vec3d eye(cam.eye.x, cam.eye.y, cam.eye.z);
            for (int y = y0; y < y1; ++y)
                for (int x = 0; x < w; ++x) {
                    V3 d = cam.dir(x, y);
                    openvdb::math::Ray<double> ray(eye, openvdb::Vec3d(d.x, d.y, d.z));
                    openvdb::Vec3d xyz, nml;
                    double t;
                    if (isect.intersectsWS(ray, xyz, nml, t)) {
                        size_t i = size_t(y) * w + x;
                        f.depth[i] = float(t);
                        f.grey[i] = shade(float(nml[0]), float(nml[1]), float(nml[2]), float(d.x), float(d.y), float(d.z));
                    }
                }
        });
        double b = now();
        uint64_t grey = 0;
        for (uint8_t c : f.grey) grey += c;
        std::printf("{\"renderer\":\"openvdb\",\"mode\":\"LevelSetRayIntersector\",\"threads\":%d,\"n\":%d,"
                    "\"width\":%d,\"height\":%d,\"seconds\":%.6f,\"hits\":%llu,\"grey_sum\":%llu,"
                    "\"grid_bytes\":%zu,\"active_voxels\":%zu,\"sample_seconds\":%.3f,\"level_set_seconds\":%.3f}\n",
                    threads, n, w, h, b - a, (unsigned long long)f.hits(), (unsigned long long)grey, grid_bytes,
                    active, t1 - t0, t2 - t1);
        std::fflush(stdout);
        if (!depth_out.empty()) write_depth(depth_out + "-t" + std::to_string(threads) + ".f32", f.depth);
    }
}
