// libFuzzer target: io::parse_scene_text on arbitrary bytes (design §4).
// Contract checked: bad input only ever throws ppm::InputError whose diagnostics name the
// file; a scene that validates round-trips — its resolved text (ppm-solve --check)
// validates again and resolves to the same text (a fixed point).
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "io/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string file = "fuzz.yaml";
  ppm::io::Scene scene;
  bool valid = false;
  ppm::fuzz::expect_only_input_errors(file, [&] {
    scene = ppm::io::parse_scene_text(text, file);
    valid = true;
  });
  if (!valid) return 0;
  std::string resolved;
  try {
    resolved = ppm::io::resolved_scene_yaml(scene);
    const auto again = ppm::io::parse_scene_text(resolved, "resolved.yaml");
    if (ppm::io::resolved_scene_yaml(again) != resolved)
      ppm::fuzz::violated("the resolved scene is not a fixed point:\n" + resolved);
  } catch (const std::exception& e) {
    ppm::fuzz::violated(std::string("the resolved scene of a valid scene does not validate: ") +
                        e.what() + "\n" + resolved);
  }
  return 0;
}
