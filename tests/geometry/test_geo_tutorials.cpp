// gmsh's own tutorials and demos (Debian package gmsh-doc, installed by tools/install-deps)
// through the CAD backend: every .geo file that defines a closed 2D or 3D domain must
// discretize without error at a spacing of 1/40 of its bounding box's largest extent
// (at most 100 000 lattice sites in the box). The test prints the files it takes and why
// it skips the others, and asserts a minimum number taken and that none fails. About
// 14 s on 2 idle cores, 20-28 s on a loaded machine (label long).
//
// The package ships some files gzip-compressed; the tutorial and demo trees are copied
// to a temporary directory with every .gz decompressed (so Include/Merge of neighbouring
// files works), and swept there. The test never installs anything: without gmsh-doc it
// fails, saying to run tools/install-deps.
#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "geometry/geo_sweep.hpp"

namespace {

namespace fs = std::filesystem;
using ppm::geometry::SweepEntry;

/// Minimum number of files taken (gmsh-doc 4.8.4 gives 76 of 90; a few fewer allowed for
/// another version's set of demos).
constexpr std::size_t kMinTaken = 70;

/// Files skipped for time, with the reason (every other file reads, meshes and fills in
/// under about 3 s on 2 cores).
const std::vector<std::pair<std::string, std::string>> kSlow = {
    {"tutorial/t8.geo",
     "slow: an animation loop of 150 'Sleep 0.01; Draw;' steps, 1.5 s per read (the sweep reads "
     "a file twice); its geometry is tutorial/t1.geo's (Include), which is taken"},
};

/// The directory holding gmsh-doc's tutorial/ and demos/ (PPM_GMSH_DOC_DIR overrides the
/// search of /usr/share/doc/gmsh*), or "" when not installed.
fs::path find_gmsh_doc() {
  std::error_code ec;
  if (const char* env = std::getenv("PPM_GMSH_DOC_DIR"))
    return fs::is_directory(fs::path(env) / "tutorial", ec) ? fs::path(env) : fs::path();
  for (const auto& top : fs::directory_iterator("/usr/share/doc", ec)) {
    if (top.path().filename().string().rfind("gmsh", 0) != 0 || !top.is_directory(ec)) continue;
    for (auto it = fs::recursive_directory_iterator(top.path(), ec);
         it != fs::recursive_directory_iterator(); it.increment(ec)) {
      if (ec) break;
      const fs::path& p = it->path();
      if (p.filename() == "tutorial" && it->is_directory(ec) &&
          (fs::exists(p / "t1.geo", ec) || fs::exists(p / "t1.geo.gz", ec)))
        return p.parent_path();
    }
  }
  return {};
}

/// Copies src to dst, gunzipping a .gz file (dst without the suffix).
void copy_or_gunzip(const fs::path& src, fs::path dst) {
  if (src.extension() != ".gz") {
    fs::copy_file(src, dst, fs::copy_options::overwrite_existing);
    return;
  }
  dst.replace_extension();
  gzFile in = gzopen(src.c_str(), "rb");
  ASSERT_NE(in, nullptr) << "cannot open " << src;
  std::ofstream out(dst, std::ios::binary);
  char buf[1 << 16];
  int n = 0;
  while ((n = gzread(in, buf, sizeof buf)) > 0) out.write(buf, n);
  const bool ok = n == 0;
  gzclose(in);
  ASSERT_TRUE(ok) << "cannot decompress " << src;
}

void copy_tree(const fs::path& src, const fs::path& dst) {
  for (const auto& e : fs::recursive_directory_iterator(src)) {
    const fs::path to = dst / fs::relative(e.path(), src);
    if (e.is_directory())
      fs::create_directories(to);
    else if (e.is_regular_file())
      copy_or_gunzip(e.path(), to);
  }
}

/// A short category for a skip reason (the full reason is printed beside it).
std::string category(const SweepEntry& e) {
  const auto has = [&](const char* s) { return e.reason.find(s) != std::string::npos; };
  if (has("calls Exit")) return "calls Exit";
  if (has("only curves")) return "no closed domain (only curves)";
  if (has("surfaces outside the plane")) return "no closed domain (surfaces, no volume)";
  if (has("defines no curve")) return "no geometry (post-processing views or API data)";
  if (has("slow")) return "slow";
  if (has("Could not") || has("not found") || has("Cannot") || has("cannot") ||
      has("No such file") || has("Unable to"))
    return "needs external files or plugins";
  return "gmsh error";
}

TEST(GeoTutorials, EveryClosedDomainDiscretizes) {
  const fs::path doc = find_gmsh_doc();
  if (doc.empty())
    GTEST_FAIL() << "gmsh's tutorial and demo .geo files were not found under "
                    "/usr/share/doc/gmsh*/ (or $PPM_GMSH_DOC_DIR/tutorial): the Debian "
                    "package gmsh-doc is not installed; run tools/install-deps";

  const fs::path work = fs::temp_directory_path() / ("ppm-gmsh-doc-" + std::to_string(::getpid()));
  fs::remove_all(work);
  for (const char* sub : {"tutorial", "demos"})
    if (fs::is_directory(doc / sub)) {
      fs::create_directories(work / sub);
      copy_tree(doc / sub, work / sub);
    }
  if (HasFatalFailure()) return;

  ppm::geometry::SweepOptions opt;
  opt.points_along_extent = 40;
  opt.max_points = 100000;
  opt.skip = kSlow;
  const auto t0 = std::chrono::steady_clock::now();
  const auto entries = ppm::geometry::sweep_geo_files(work.string(), opt);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::size_t taken = 0, failed = 0;
  std::map<std::string, int> skipped;
  std::cout << std::setprecision(3);
  for (const auto& e : entries) {
    const std::string rel = fs::path(e.file).lexically_relative(work).generic_string();
    switch (e.outcome) {
      case SweepEntry::Outcome::taken:
        ++taken;
        std::cout << "taken   " << rel << ": " << e.dim << "D, d = " << e.spacing << ", "
                  << e.points << " points, measure " << e.measure << ", " << e.reason << ", "
                  << e.seconds << " s\n";
        break;
      case SweepEntry::Outcome::skipped:
        ++skipped[category(e)];
        std::cout << "skipped " << rel << " [" << category(e) << "]: " << e.reason << "\n";
        break;
      case SweepEntry::Outcome::failed:
        ++failed;
        std::cout << "FAILED  " << rel << ": " << e.dim << "D, d = " << e.spacing << ": "
                  << e.reason << "\n";
        ADD_FAILURE() << rel << " defines a closed domain but failed to discretize: " << e.reason;
        break;
    }
  }
  std::cout << entries.size() << " .geo files, " << taken << " taken, " << failed
            << " failed, skipped:";
  for (const auto& [c, n] : skipped) std::cout << " " << n << " " << c << ";";
  std::cout << " " << seconds << " s\n";
  RecordProperty("taken", static_cast<int>(taken));
  RecordProperty("files", static_cast<int>(entries.size()));

  EXPECT_GE(taken, kMinTaken);
  EXPECT_EQ(failed, 0u);
  fs::remove_all(work);
}

}  // namespace
