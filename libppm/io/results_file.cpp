// results.h5 streaming writer and checked reader (design §5; docs/file-schema.md).
// Layout: root attributes (schema_version, ppm_file = "results", ppm_version, scene),
// /model (everything of model.h5), /steps/<k> (attributes time, step; one dataset per
// field plus `broken`), /history (one row per time step).
#include "io/results_file.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <system_error>

#include "config.hpp"
#include "core/error.hpp"
#include "io/hdf5_file.hpp"

namespace ppm::io {
namespace {

using h5::join;

[[noreturn]] void fail(const std::string& file, const std::string& key,
                       const std::string& message) {
  throw InputError(std::vector<Diagnostic>{Diagnostic{file, 0, 0, key, message}});
}

std::string str(Index v) {
  return std::to_string(v);
}

bool valid_link_name(const std::string& name) {
  return !name.empty() && name != "." && name != ".." && name.find('/') == std::string::npos &&
         name.find('\0') == std::string::npos;
}

std::string step_group(Index step) {
  return "/steps/" + str(step);
}

/// Parses a canonical non-negative decimal ("0", "17"; not "017", "+1", "1e3").
bool parse_step_name(const std::string& name, Index& step) {
  if (name.empty() || name.size() > 18) return false;
  if (name.size() > 1 && name[0] == '0') return false;
  Index v = 0;
  for (char c : name) {
    if (c < '0' || c > '9') return false;
    v = 10 * v + (c - '0');
  }
  step = v;
  return true;
}

void remove_quietly(const std::string& path) {
  std::error_code ec;
  std::filesystem::remove(path, ec);
}

/// The scalar columns in file order: `scalar_names` first, then any others by name.
std::vector<std::string> scalar_order(const History& history) {
  std::vector<std::string> order = history.scalar_names;
  for (const auto& [name, values] : history.scalars) {
    if (std::find(order.begin(), order.end(), name) == order.end()) order.push_back(name);
  }
  return order;
}

}  // namespace

Index History::rows() const {
  if (!scalar_names.empty()) {
    const auto it = scalars.find(scalar_names.front());
    if (it != scalars.end()) return static_cast<Index>(it->second.size());
  }
  if (!scalars.empty()) return static_cast<Index>(scalars.begin()->second.size());
  if (!reactions.empty() && dim > 0) {
    return static_cast<Index>(reactions.begin()->second.size()) / dim;
  }
  return 0;
}

// ====================================================================== writer

struct ResultsWriter::Impl {
  std::string path;
  std::string tmp;
  h5::File file;
  Index num_points = 0;
  Index num_bonds = 0;
  int dim = 2;
  std::set<Index> steps;
  bool closed = false;

  Impl(std::string p, h5::File f) : path(std::move(p)), tmp(f.path()), file(std::move(f)) {}
};

ResultsWriter::ResultsWriter(const std::string& path, const Model& model,
                             const std::string& resolved_scene) {
  detail::check_model(model, path, "/model");
  const std::string tmp = path + ".tmp";
  impl_ = std::make_unique<Impl>(path, h5::File(tmp, h5::File::Mode::create));
  try {
    auto& f = impl_->file;
    f.write_attribute("/", "schema_version", static_cast<std::int64_t>(kSchemaVersion));
    f.write_attribute("/", "ppm_file", std::string("results"));
    f.write_attribute("/", "ppm_version", std::string(PPM_VERSION));
    f.write_attribute("/", "scene", resolved_scene);
    detail::write_model_group(f, "/model", model);
    f.create_group("/steps");
    f.flush();
    impl_->num_points = model.points.size();
    impl_->num_bonds = model.family.num_bonds();
    impl_->dim = model.points.dim;
  } catch (...) {
    impl_.reset();  // closes the HDF5 file before removing it
    remove_quietly(tmp);
    throw;
  }
}

ResultsWriter::~ResultsWriter() {
  if (impl_ && !impl_->closed) {
    const std::string tmp = impl_->tmp;
    impl_.reset();  // closes the HDF5 file first
    remove_quietly(tmp);
  }
}

void ResultsWriter::write_step(const StepData& step) {
  if (!impl_ || impl_->closed) throw Error("ResultsWriter::write_step after close()");
  auto& im = *impl_;
  const std::string group = step_group(step.step);
  if (step.step < 0) fail(im.path, group, "step number must be >= 0");
  if (im.steps.count(step.step) != 0) fail(im.path, group, "step written twice");
  if (!std::isfinite(step.time)) fail(im.path, group, "time must be finite");
  // Check everything before writing anything, so a refused step leaves no trace.
  for (const auto& [name, field] : step.fields) {
    const std::string key = join(group, name);
    if (!valid_link_name(name) || name == "broken") {
      fail(im.path, key, "invalid field name '" + name + "'");
    }
    if (field.columns < 1) fail(im.path, key, "columns must be >= 1");
    const Index want = im.num_points * field.columns;
    if (static_cast<Index>(field.values.size()) != want) {
      fail(im.path, key,
           "expected " + str(want) + " values (N = " + str(im.num_points) + " x " +
               str(field.columns) + " columns), found " +
               str(static_cast<Index>(field.values.size())));
    }
  }
  if (!step.broken.empty()) {
    if (static_cast<Index>(step.broken.size()) != im.num_bonds) {
      fail(im.path, join(group, "broken"),
           "expected " + str(im.num_bonds) + " bond flags, found " +
               str(static_cast<Index>(step.broken.size())));
    }
    for (std::uint8_t b : step.broken) {
      if (b > 1) fail(im.path, join(group, "broken"), "bond flags must be 0 or 1");
    }
  }
  im.file.create_group(group);
  im.file.write_attribute(group, "step", static_cast<std::int64_t>(step.step));
  im.file.write_attribute(group, "time", step.time);
  for (const auto& [name, field] : step.fields) {
    const std::span<const double> values(field.values);
    if (field.columns == 1) {
      im.file.write(join(group, name), values);
    } else {
      im.file.write(join(group, name), values, field.columns);
    }
  }
  if (!step.broken.empty()) {
    im.file.write(join(group, "broken"), std::span<const std::uint8_t>(step.broken));
  }
  im.file.flush();
  im.steps.insert(step.step);
}

void ResultsWriter::check_history(const History& history) const {
  const auto& im = *impl_;
  const Index rows = history.rows();
  if (!valid_dimension(history.dim)) {
    fail(im.path, "/history", "history dim must be 2 or 3, found " + str(history.dim));
  }
  const auto order = scalar_order(history);
  for (const auto& name : order) {
    const std::string key = join("/history", name);
    if (!valid_link_name(name) || name == "reaction") {
      fail(im.path, key, "invalid history column name '" + name + "'");
    }
    const auto it = history.scalars.find(name);
    if (it == history.scalars.end()) fail(im.path, key, "listed in scalar_names but has no data");
    if (static_cast<Index>(it->second.size()) != rows) {
      fail(im.path, key,
           "expected " + str(rows) + " rows, found " + str(static_cast<Index>(it->second.size())));
    }
  }
  for (const auto& [set, values] : history.reactions) {
    const std::string key = join("/history/reaction", set);
    if (!valid_link_name(set)) fail(im.path, key, "invalid set name '" + set + "'");
    if (static_cast<Index>(values.size()) != rows * history.dim) {
      fail(im.path, key,
           "expected " + str(rows) + " x " + str(history.dim) + " values, found " +
               str(static_cast<Index>(values.size())));
    }
  }
}

void ResultsWriter::write_history(const History& history) {
  check_history(history);
  auto& f = impl_->file;
  const Index rows = history.rows();
  const auto order = scalar_order(history);
  if (f.exists("/history")) f.remove("/history");
  f.create_group("/history");
  f.write_attribute("/history", "dim", static_cast<std::int64_t>(history.dim));
  f.write_attribute("/history", "rows", static_cast<std::int64_t>(rows));
  f.write_attribute("/history", "scalar_names", order);
  for (const auto& name : order) {
    f.write(join("/history", name), std::span<const double>(history.scalars.at(name)));
  }
  f.create_group("/history/reaction");
  for (const auto& [set, values] : history.reactions) {
    f.write(join("/history/reaction", set), std::span<const double>(values),
            static_cast<Index>(history.dim));
  }
}

void ResultsWriter::close(const History& history) {
  if (!impl_ || impl_->closed) throw Error("ResultsWriter::close called twice");
  auto& im = *impl_;
  check_history(history);  // a refused history leaves the writer usable
  try {
    write_history(history);
    if (im.file.exists("/checkpoint")) im.file.remove("/checkpoint");
    im.file.close();
    std::error_code ec;
    std::filesystem::rename(im.tmp, im.path, ec);
    if (ec) fail(im.path, "/", "cannot rename " + im.tmp + " to " + im.path + ": " + ec.message());
  } catch (...) {
    const std::string tmp = im.tmp;
    impl_.reset();
    remove_quietly(tmp);
    throw;
  }
  im.closed = true;
}

void ResultsWriter::checkpoint(const History& history, const CheckpointData& state) {
  if (!impl_ || impl_->closed) throw Error("ResultsWriter::checkpoint after close()");
  auto& im = *impl_;
  write_history(history);
  auto& f = im.file;
  if (f.exists("/checkpoint")) f.remove("/checkpoint");
  f.create_group("/checkpoint");
  for (const auto& [name, v] : state.reals)
    f.write(join("/checkpoint", name), std::span<const double>(v));
  for (const auto& [name, v] : state.flags)
    f.write(join("/checkpoint", name), std::span<const std::uint8_t>(v));
  std::vector<std::string> names;
  std::vector<double> values;
  for (const auto& [name, v] : state.scalars) names.push_back(name), values.push_back(v);
  f.write_attribute("/checkpoint", "scalar_names", names);
  f.write_attribute("/checkpoint", "note", state.note);
  f.write("/checkpoint/scalar_values", std::span<const double>(values));
  f.close();
  const std::string part = im.path + ".part";
  std::error_code ec;
  std::filesystem::copy_file(im.tmp, part, std::filesystem::copy_options::overwrite_existing, ec);
  if (!ec) std::filesystem::rename(part, im.path, ec);
  if (ec) {
    remove_quietly(part);
    fail(im.path, "/checkpoint", "cannot write the checkpoint: " + ec.message());
  }
  im.file = h5::File(im.tmp, h5::File::Mode::read_write);
}

std::unique_ptr<ResultsWriter> ResultsWriter::resume(const std::string& path, Index last_step) {
  ResultsReader check(path);  // validates the whole file first
  if (!check.has_checkpoint())
    fail(path, "/checkpoint",
         "no checkpoint in this results file (the run finished or never "
         "reached one); nothing to restart");
  const Model& model = check.model();
  const std::string tmp = path + ".tmp";
  std::error_code ec;
  std::filesystem::copy_file(path, tmp, std::filesystem::copy_options::overwrite_existing, ec);
  if (ec) fail(path, "/", "cannot copy to " + tmp + ": " + ec.message());
  std::unique_ptr<ResultsWriter> w(new ResultsWriter());
  w->impl_ = std::make_unique<Impl>(path, h5::File(tmp, h5::File::Mode::read_write));
  auto& im = *w->impl_;
  im.num_points = model.points.size();
  im.num_bonds = model.family.num_bonds();
  im.dim = model.points.dim;
  for (Index s : check.steps()) {
    if (s > last_step)
      im.file.remove(step_group(s));
    else
      im.steps.insert(s);
  }
  return w;
}

// ====================================================================== reader

struct ResultsReader::Impl {
  h5::File file;
  Model model;
  std::string scene;
  std::vector<Index> steps;
  explicit Impl(const std::string& path) : file(path, h5::File::Mode::read) {}
};

ResultsReader::ResultsReader(const std::string& path) : impl_(std::make_unique<Impl>(path)) {
  auto& f = impl_->file;
  detail::check_schema(f, "/", "results");
  impl_->scene = f.read_attribute_string("/", "scene");
  impl_->model = detail::read_model_group(f, "/model");
  for (const auto& name : f.children("/steps")) {
    Index step = 0;
    const std::string group = join("/steps", name);
    if (!parse_step_name(name, step)) {
      f.fail(group, "step groups must be named by their step number");
    }
    if (!f.is_group(group)) f.fail(group, "is not a group");
    const std::int64_t attr = f.read_attribute_i64(group, "step");
    if (attr != step) {
      f.fail(group, "attribute 'step' = " + str(attr) + " differs from the group name");
    }
    if (!std::isfinite(f.read_attribute_f64(group, "time"))) {
      f.fail(group, "attribute 'time' is not finite");
    }
    impl_->steps.push_back(step);
  }
  std::sort(impl_->steps.begin(), impl_->steps.end());
  f.require_group("/history");
}

ResultsReader::~ResultsReader() = default;

const Model& ResultsReader::model() const {
  return impl_->model;
}
const std::string& ResultsReader::resolved_scene() const {
  return impl_->scene;
}
std::vector<Index> ResultsReader::steps() const {
  return impl_->steps;
}

StepData ResultsReader::read_step(Index step) const {
  const auto& f = impl_->file;
  const auto& steps = impl_->steps;
  const std::string group = step_group(step);
  if (!std::binary_search(steps.begin(), steps.end(), step)) {
    std::string stored;
    for (Index s : steps) stored += (stored.empty() ? "" : ", ") + str(s);
    f.fail(group, "no such step (stored: " + (stored.empty() ? "none" : stored) + ")");
  }
  const Index n = impl_->model.points.size();
  const Index nnz = impl_->model.family.num_bonds();
  StepData out;
  out.step = step;
  out.time = f.read_attribute_f64(group, "time");
  for (const auto& name : f.children(group)) {
    const std::string path = join(group, name);
    if (!f.is_dataset(path)) continue;  // groups below a step are not fields
    if (name == "broken") {
      out.broken = f.read_1d<std::uint8_t>(path);
      if (static_cast<Index>(out.broken.size()) != nnz) {
        f.fail(path, "expected " + str(nnz) + " bond flags (bonds in /model/families), found " +
                         str(static_cast<Index>(out.broken.size())));
      }
      for (std::uint8_t b : out.broken) {
        if (b > 1) f.fail(path, "bond flags must be 0 or 1");
      }
      continue;
    }
    auto array = f.read<double>(path);
    if (array.rows != n) {
      f.fail(path,
             "expected " + str(n) + " rows (points in /model/points), found " + str(array.rows));
    }
    FieldData field;
    field.columns = static_cast<int>(array.cols);
    field.values = std::move(array.values);
    out.fields.emplace(name, std::move(field));
  }
  return out;
}

bool ResultsReader::has_checkpoint() const {
  return impl_->file.is_group("/checkpoint");
}

CheckpointData ResultsReader::checkpoint() const {
  const auto& f = impl_->file;
  if (!has_checkpoint()) f.fail("/checkpoint", "no checkpoint in this results file");
  CheckpointData out;
  for (const auto& name : f.children("/checkpoint")) {
    const std::string path = join("/checkpoint", name);
    if (!f.is_dataset(path) || name == "scalar_values") continue;
    if (f.info(path).type == "uint8")
      out.flags[name] = f.read_1d<std::uint8_t>(path);
    else
      out.reals[name] = f.read_1d<double>(path);
  }
  const auto names = f.read_attribute_strings("/checkpoint", "scalar_names");
  const auto values = f.read_1d<double>("/checkpoint/scalar_values");
  if (names.size() != values.size())
    f.fail("/checkpoint/scalar_values", "expected " + str(static_cast<Index>(names.size())) +
                                            " values (one per scalar_names entry)");
  for (std::size_t k = 0; k < names.size(); ++k) out.scalars[names[k]] = values[k];
  if (f.has_attribute("/checkpoint", "note"))
    out.note = f.read_attribute_string("/checkpoint", "note");
  return out;
}

History ResultsReader::history() const {
  const auto& f = impl_->file;
  History h;
  const std::int64_t dim = f.read_attribute_i64("/history", "dim");
  if (!valid_dimension(static_cast<int>(dim))) {
    f.fail("/history", "attribute 'dim' must be 2 or 3, found " + std::to_string(dim));
  }
  h.dim = static_cast<int>(dim);
  std::vector<std::string> order;
  if (f.has_attribute("/history", "scalar_names")) {
    order = f.read_attribute_strings("/history", "scalar_names");
  }
  for (const auto& name : f.children("/history")) {
    if (f.is_dataset(join("/history", name)) &&
        std::find(order.begin(), order.end(), name) == order.end()) {
      order.push_back(name);
    }
  }
  Index rows = -1;
  const auto check_rows = [&](const std::string& path, Index found) {
    if (rows < 0) rows = found;
    if (found != rows) {
      f.fail(path, "expected " + str(rows) + " rows (like the other history columns), found " +
                       str(found));
    }
  };
  for (const auto& name : order) {
    const std::string path = join("/history", name);
    auto values = f.read_1d<double>(path);
    check_rows(path, static_cast<Index>(values.size()));
    h.scalar_names.push_back(name);
    h.scalars.emplace(name, std::move(values));
  }
  if (f.has_attribute("/history", "rows")) {
    const std::int64_t stored = f.read_attribute_i64("/history", "rows");
    if (stored != std::max<Index>(rows, 0) && !(rows < 0 && stored == 0)) {
      f.fail("/history", "attribute 'rows' = " + str(stored) + " but the columns have " +
                             str(std::max<Index>(rows, 0)) + " rows");
    }
  }
  if (f.exists("/history/reaction")) {
    for (const auto& set : f.children("/history/reaction")) {
      const std::string path = join("/history/reaction", set);
      auto array = f.read<double>(path, 2, dim);
      check_rows(path, array.rows);
      h.reactions.emplace(set, std::move(array.values));
    }
  }
  return h;
}

}  // namespace ppm::io
