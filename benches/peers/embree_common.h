// embree_common.h: what the two Embree programs of the peer benchmark share
// (embree_iso.cpp, embree_spheres.cpp): the frame loop over one scene with
// rtcIntersect1 and 4x2 / 4x4 packets (rtcIntersect8 / 16, rays flagged
// coherent), timed with ray generation, a two-light Lambert shade from the
// geometric normal and the depth store; and the thread-count list flag.
#pragma once

#include <embree3/rtcore.h>

#include "common.h"

namespace peers {

struct Tracer {
    RTCScene scene;
    const Camera& cam;
    Shade shade;
    Frame& f;

    void store(int x, int y, float t, float nx, float ny, float nz, V3 d) {
        size_t i = size_t(y) * f.w + x;
        f.depth[i] = t;
        f.grey[i] = shade(nx, ny, nz, float(d.x), float(d.y), float(d.z));
    }

    void rows1(int y0, int y1) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
        for (int y = y0; y < y1; ++y)
            for (int x = 0; x < f.w; ++x) {
                V3 d = cam.dir(x, y);
                RTCRayHit rh;
                rh.ray.org_x = float(cam.eye.x); rh.ray.org_y = float(cam.eye.y); rh.ray.org_z = float(cam.eye.z);
                rh.ray.dir_x = float(d.x); rh.ray.dir_y = float(d.y); rh.ray.dir_z = float(d.z);
                rh.ray.tnear = 0.0f; rh.ray.tfar = MISS; rh.ray.time = 0.0f;
                rh.ray.mask = UINT32_MAX; rh.ray.id = 0; rh.ray.flags = 0;
                rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
                rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
                rtcIntersect1(scene, &ctx, &rh);
                if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) store(x, y, rh.ray.tfar, rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z, d);
            }
    }

    // Packets of PW x PH pixels (N = PW * PH lanes).
    template <int PW, int PH, class RH, class Isect>
    void rows_packet(int y0, int y1, Isect isect) {
        constexpr int N = PW * PH;
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
        for (int y = y0; y < y1; y += PH)
            for (int x = 0; x < f.w; x += PW) {
                alignas(64) int valid[N];
                RH rh;
                V3 dirs[N];
                for (int l = 0; l < N; ++l) {
                    int px = x + l % PW, py = y + l / PW;
                    valid[l] = px < f.w && py < y1 ? -1 : 0;
                    V3 d = valid[l] ? cam.dir(px, py) : cam.forward;
                    dirs[l] = d;
                    rh.ray.org_x[l] = float(cam.eye.x); rh.ray.org_y[l] = float(cam.eye.y); rh.ray.org_z[l] = float(cam.eye.z);
                    rh.ray.dir_x[l] = float(d.x); rh.ray.dir_y[l] = float(d.y); rh.ray.dir_z[l] = float(d.z);
                    rh.ray.tnear[l] = 0.0f; rh.ray.tfar[l] = MISS; rh.ray.time[l] = 0.0f;
                    rh.ray.mask[l] = UINT32_MAX; rh.ray.id[l] = 0; rh.ray.flags[l] = 0;
                    rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
                    rh.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;
                }
                isect(valid, scene, &ctx, &rh);
                for (int l = 0; l < N; ++l)
                    if (valid[l] && rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID)
                        store(x + l % PW, y + l / PW, rh.ray.tfar[l], rh.hit.Ng_x[l], rh.hit.Ng_y[l], rh.hit.Ng_z[l], dirs[l]);
            }
    }
};

std::vector<int> int_list(const char* s) {
    std::vector<int> v;
    for (const char* p = s; *p;) {
        v.push_back(std::atoi(p));
        while (*p && *p != ',') ++p;
        if (*p) ++p;
    }
    return v;
}

// Every (threads, mode) frame of `scene` from `cam`: modes x1, x8 (4x2
// packets) and x16 (4x4), each timed from its first ray to its last store;
// `print(mode, threads, seconds, frame)` writes the program's JSON line, and
// with `depth_out` each frame's depth goes to <depth_out>-<mode>-t<threads>.f32.
template <class Print>
void frames(RTCScene scene, const Camera& cam, int w, int h, const std::vector<int>& thread_counts,
            const std::string& depth_out, Print print) {
    const char* modes[] = {"x1", "x8", "x16"};
    for (int threads : thread_counts)
        for (const char* mode : modes) {
            Frame f(w, h);
            Tracer tr{scene, cam, Shade{}, f};
            double a = now();
            const std::string m = mode;
            parallel_rows(h, 4, threads, [&](int y0, int y1) {
                if (m == "x1") tr.rows1(y0, y1);
                else if (m == "x8") tr.rows_packet<4, 2, RTCRayHit8>(y0, y1, rtcIntersect8);
                else tr.rows_packet<4, 4, RTCRayHit16>(y0, y1, rtcIntersect16);
            });
            double b = now();
            print(mode, threads, b - a, f);
            std::fflush(stdout);
            if (!depth_out.empty())
                write_depth(depth_out + "-" + mode + "-t" + std::to_string(threads) + ".f32", f.depth);
        }
}

// The sum of a frame's grey levels (printed, so that shading is not
// optimised away and the modes can be compared).
inline uint64_t grey_sum(const Frame& f) {
    uint64_t grey = 0;
    for (uint8_t c : f.grey) grey += c;
    return grey;
}

}  // namespace peers
