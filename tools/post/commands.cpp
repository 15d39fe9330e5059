#include "post/commands.hpp"

#if PPM_POST_VTK
#include "post/vtk_commands.hpp"
#endif

namespace ppm::post {

std::vector<Command> register_commands(CLI::App& app) {
  std::vector<Command> out;
  out.push_back(add_info(app));
  out.push_back(add_load_curve(app));
  out.push_back(add_energy(app));
  out.push_back(add_history(app));
  out.push_back(add_diff(app));
  out.push_back(add_crack_path(app));
  out.push_back(add_aperture(app));
  out.push_back(add_compare(app));
#if PPM_POST_VTK
  for (auto& c : add_vtk_commands(app)) out.push_back(std::move(c));
#endif
  return out;
}

}  // namespace ppm::post
