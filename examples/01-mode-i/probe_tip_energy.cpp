// Probe (not a test; examples/01-mode-i/README.md "Why the crack starts late"): runs a
// scene step by step and prints, every few steps, the largest bond energy ratio w / w_cr of
// the unbroken bonds, where that bond is, the top reaction and the broken-bond count.
// Usage: probe_tip_energy SCENE MODEL.h5 DT T_END EVERY [THREADS]
// Build by hand against a build tree (see examples/01-mode-i/probe.sh).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "io/model_file.hpp"
#include "io/scene.hpp"
#include "simulation/simulation.hpp"

int main(int argc, char** argv) {
  if (argc < 6) {
    std::fprintf(stderr, "usage: %s SCENE MODEL.h5 DT T_END EVERY [THREADS]\n", argv[0]);
    return 2;
  }
  const auto scene = ppm::io::load_scene(argv[1]);
  const auto model = ppm::io::read_model(argv[2]);
  const double dt = std::atof(argv[3]), t_end = std::atof(argv[4]);
  const int every = std::atoi(argv[5]);
  const int threads = argc > 6 ? std::atoi(argv[6]) : 1;
  ppm::simulation::Simulation sim(scene, model, threads);
  const auto& fam = model.family;
  const auto& pts = model.points;
  const int dim = scene.dimension;
  std::printf("# d = %g, delta = %g, N = %zu, w_cr(0) = %.6g\n", pts.spacing, model.horizon,
              static_cast<std::size_t>(pts.size()), sim.critical_bond_energy(0));
  std::printf(
      "# t u_top_y reaction_top_y broken max_w/wcr x_mid y_mid angle_deg n>0.5 "
      "n>0.9 p_at_max tip_x\n");
  int step = 0;
  while (sim.time() < t_end - 1e-9 * dt) {
    std::string why;
    if (!sim.advance(dt, &why)) {
      std::fprintf(stderr, "step failed at t = %g: %s\n", sim.time(), why.c_str());
      return 1;
    }
    if (++step % every != 0 && sim.time() < t_end - 1e-9 * dt) continue;
    const auto w = sim.bond_energy();
    const auto br = sim.broken();
    const auto u = sim.displacement();
    const auto p = sim.pressure();
    double best = 0.0, bx = 0, by = 0, ang = 0, bp = 0, tip = 0;
    long n5 = 0, n9 = 0;
    for (ppm::Index i = 0; i < static_cast<ppm::Index>(pts.size()); ++i)
      for (ppm::Index b = fam.begin(i); b < fam.end(i); ++b) {
        const ppm::Index j = fam.neighbors[b];
        if (j < i) continue;
        if (br[b]) {  // crack tip: the largest x of bonds broken during the run
          if (!fam.precut[b]) tip = std::max(tip, 0.5 * (pts.x[i * dim] + pts.x[j * dim]));
          continue;
        }
        const double wcr = 0.5 * (sim.critical_bond_energy(i) + sim.critical_bond_energy(j));
        const double r = w[b] / wcr;
        n5 += r > 0.5;
        n9 += r > 0.9;
        if (r > best) {
          best = r;
          bx = 0.5 * (pts.x[i * dim] + pts.x[j * dim]);
          by = 0.5 * (pts.x[i * dim + 1] + pts.x[j * dim + 1]);
          ang =
              std::atan2(pts.x[j * dim + 1] - pts.x[i * dim + 1], pts.x[j * dim] - pts.x[i * dim]) *
              180.0 / M_PI;
          bp = p.empty() ? 0.0 : 0.5 * (p[i] + p[j]);
        }
      }
    double utop = 0.0;
    const auto& top = model.sets.at("top");
    for (auto q : top) utop += u[q * dim + 1];
    utop /= static_cast<double>(top.size());
    std::printf("%g %.5g %.6g %ld %.5f %.5g %.5g %.1f %ld %ld %.4g %.5g\n", sim.time(), utop,
                sim.reaction("top")[1], static_cast<long>(sim.broken_bond_count()), best, bx, by,
                ang, n5, n9, bp, tip);
    std::fflush(stdout);
  }
  return 0;
}
