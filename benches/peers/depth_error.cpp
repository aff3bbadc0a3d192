// depth_error.cpp: one renderer's depth against the reference (issue 13's
// error columns of the peer benchmark).
//
// Reads a W x H depth file (a renderer's, f32 LE, +inf miss, as `octree
// render --depth-out` writes) and the (W/4) x (H/4) reference of
// reference.cpp, compares the renderer at pixels (4i, 4j) with the reference
// ray of the same pixel, and prints one JSON line: the error along the ray
// |t - t_ref| in voxels of 1/n (mean, p50, p90, p99 over the rays both hit)
// and the silhouette mismatches (share of the rays exactly one of them hits).
//
// Built by benches/peers/run:
//   g++ -O2 -march=native -ffp-contract=off -std=c++17 depth_error.cpp
// Usage: depth_error --n 512 --width 1600 --height 1200 --ref ref.f32 --depth d.f32 --name embree
#include <algorithm>

#include "common.h"

using namespace peers;

int main(int argc, char** argv) {
    int n = std::atoi(flag(argc, argv, "--n", "512"));
    int w = std::atoi(flag(argc, argv, "--width", "1600"));
    int h = std::atoi(flag(argc, argv, "--height", "1200"));
    std::string name = flag(argc, argv, "--name", "?");
    int rw = w / 4, rh = h / 4;
    std::vector<float> ref = read_depth(flag(argc, argv, "--ref", "reference.f32"), size_t(rw) * rh);
    std::vector<float> d = read_depth(flag(argc, argv, "--depth", "depth.f32"), size_t(w) * h);
    std::vector<double> err;
    uint64_t mismatch = 0;
    double sum = 0, signed_sum = 0;
    for (int j = 0; j < rh; ++j)
        for (int i = 0; i < rw; ++i) {
            float r = ref[size_t(j) * rw + i], t = d[size_t(4 * j) * w + 4 * i];
            bool rh_ = r != MISS, th = t != MISS;
            if (rh_ != th) ++mismatch;
            if (rh_ && th) {
                double e = (double(t) - double(r)) * n;
                err.push_back(std::fabs(e));
                sum += std::fabs(e);
                signed_sum += e;
            }
        }
    std::sort(err.begin(), err.end());
    auto pct = [&](double p) -> double {
        if (err.empty()) return NAN;
        size_t k = std::min(err.size() - 1, size_t(std::ceil(p * err.size())) - (p > 0 ? 1 : 0));
        return err[k];
    };
    double m = err.empty() ? NAN : sum / err.size();
    double ms = err.empty() ? NAN : signed_sum / err.size();
    std::printf("{\"renderer\":\"%s\",\"rays\":%zu,\"both_hit\":%zu,\"mean\":%.6g,\"signed_mean\":%.6g,"
                "\"p50\":%.6g,\"p90\":%.6g,\"p99\":%.6g,\"max\":%.6g,\"silhouette_mismatch\":%.6g}\n",
                name.c_str(), ref.size(), err.size(), m, ms, pct(0.5), pct(0.9), pct(0.99),
                err.empty() ? NAN : err.back(), double(mismatch) / ref.size());
}
