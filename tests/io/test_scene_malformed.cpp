// The malformed-scene corpus: every file in tests/scenes/malformed states, in its
// leading `# expect: LINE KEY` comments, the diagnostics the parser must produce (KEY
// `-` for a problem with no key: invalid YAML, an empty file). Each must be rejected
// with an InputError that contains a diagnostic at exactly that line for exactly that
// key, and carries the file name.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "io/scene.hpp"

namespace ppm::io {
namespace {

namespace fs = std::filesystem;

struct Expectation {
  int line = 0;
  std::string key;
};

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<Expectation> expectations(const std::string& text) {
  std::vector<Expectation> out;
  std::istringstream in(text);
  std::string line;
  const std::string tag = "# expect:";
  while (std::getline(in, line)) {
    if (line.rfind(tag, 0) != 0) continue;
    std::istringstream fields(line.substr(tag.size()));
    Expectation e;
    fields >> e.line >> e.key;
    if (e.key == "-") e.key.clear();
    out.push_back(e);
  }
  return out;
}

std::vector<fs::path> corpus(const char* folder) {
  std::vector<fs::path> files;
  for (const auto& entry :
       fs::directory_iterator(fs::path(PPM_SOURCE_DIR) / "tests/scenes" / folder))
    if (entry.path().extension() == ".yaml") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

TEST(MalformedScenes, CorpusIsLargeAndEveryFileStatesItsExpectation) {
  const auto files = corpus("malformed");
  EXPECT_GE(files.size(), 35u);
  for (const auto& f : files)
    EXPECT_FALSE(expectations(read_text(f)).empty()) << f << " has no '# expect:' line";
}

TEST(MalformedScenes, EachIsRejectedWithItsLineAndKey) {
  for (const auto& f : corpus("malformed")) {
    SCOPED_TRACE(f.filename().string());
    const std::string text = read_text(f);
    const std::string name = f.filename().string();
    try {
      parse_scene_text(text, name);
      ADD_FAILURE() << name << " parsed without error";
    } catch (const InputError& e) {
      const auto& ds = e.diagnostics();
      ASSERT_FALSE(ds.empty());
      for (const auto& d : ds) EXPECT_EQ(d.file, name);
      for (const auto& x : expectations(text)) {
        const bool found = std::any_of(ds.begin(), ds.end(), [&](const Diagnostic& d) {
          return d.line == x.line && d.key == x.key;
        });
        EXPECT_TRUE(found) << "expected a diagnostic at line " << x.line << " for key '" << x.key
                           << "'; got:\n"
                           << e.what();
      }
    }
  }
}

TEST(MalformedScenes, ManyErrorsAreAllReportedInLineOrder) {
  const fs::path f = fs::path(PPM_SOURCE_DIR) / "tests/scenes/malformed/many_errors_at_once.yaml";
  const std::string text = read_text(f);
  try {
    parse_scene_text(text, "many.yaml");
    FAIL() << "parsed without error";
  } catch (const InputError& e) {
    const auto& ds = e.diagnostics();
    EXPECT_EQ(ds.size(), expectations(text).size()) << e.what();
    for (std::size_t i = 1; i < ds.size(); ++i) EXPECT_LE(ds[i - 1].line, ds[i].line);
    // what() lists every diagnostic as file:line:col: key: message, one per line.
    const std::string all = e.what();
    EXPECT_EQ(std::count(all.begin(), all.end(), '\n') + 1, static_cast<long>(ds.size()));
    EXPECT_EQ(e.exit_code(), ExitCode::bad_input);
  }
}

TEST(ValidScenes, EveryValidCorpusFileParsesWithoutErrorOrWarning) {
  const auto files = corpus("valid");
  EXPECT_GE(files.size(), 3u);
  for (const auto& f : files) {
    SCOPED_TRACE(f.filename().string());
    try {
      const Scene s = load_scene(f.string());
      EXPECT_TRUE(s.warnings.empty()) << s.warnings.front();
      EXPECT_FALSE(s.materials.empty());
    } catch (const InputError& e) {
      ADD_FAILURE() << e.what();
    }
  }
}

}  // namespace
}  // namespace ppm::io
