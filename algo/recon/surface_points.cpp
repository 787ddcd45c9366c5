#include "algo/recon/surface_points.h"

#include <algorithm>
#include <cmath>

namespace fm::recon {
namespace {

struct Emitter {
  const TsdfVolume& vol;
  const SurfacePointParams& p;
  const Eigen::Isometry3d& T;
  std::vector<Vec3>& points;
  std::vector<Vec3>& normals;

  void edge(int i, int j, int k, int di, int dj, int dk) const {
    const Voxel& a = vol.voxel(i, j, k);
    const Voxel& b = vol.voxel(i + di, j + dj, k + dk);
    if (a.weight < p.min_weight || b.weight < p.min_weight) return;
    const float fa = voxel_tsdf(a), fb = voxel_tsdf(b);
    if ((fa > 0.0f) == (fb > 0.0f) || fa == fb) return;
    if (std::min(std::fabs(fa), std::fabs(fb)) >= 1.0f) return;
    const float t = zero_crossing_fraction(fa, fb);
    const Vec3f ca = vol.voxel_centre(i, j, k), cb = vol.voxel_centre(i + di, j + dj, k + dk);
    const Vec3f x = ca + t * (cb - ca);
    Vec3f g;
    if (!vol.gradient(x, g) || g.squaredNorm() <= 0.0f) return;
    points.push_back(T * x.cast<double>());
    normals.push_back(T.linear() * g.normalized().cast<double>());
  }
};

}  // namespace

void extract_surface_points(const TsdfVolume& vol, const SurfacePointParams& p, const Eigen::Isometry3d& T_out_world,
                            std::vector<Vec3>& points, std::vector<Vec3>& normals) {
  points.clear();
  normals.clear();
  const Emitter e{vol, p, T_out_world, points, normals};
  const int n = vol.resolution();
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        if (vol.voxel(i, j, k).weight < p.min_weight) continue;
        if (i + 1 < n) e.edge(i, j, k, 1, 0, 0);
        if (j + 1 < n) e.edge(i, j, k, 0, 1, 0);
        if (k + 1 < n) e.edge(i, j, k, 0, 0, 1);
      }
    }
  }
}

}  // namespace fm::recon
