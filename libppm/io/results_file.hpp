// results.h5 (design §5; schema in docs/file-schema.md): everything of model.h5 under
// /model, fields per output step under /steps/<k>, and /history (one row per step).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "io/model_file.hpp"

namespace ppm::io {

/// One output step: named fields, each a flat array with `columns` values per row
/// (e.g. displacement: rows = N, columns = dim).
struct FieldData {
  std::vector<double> values;
  int columns = 1;
};
struct StepData {
  Index step = 0;
  double time = 0.0;
  std::map<std::string, FieldData> fields;  ///< float64 fields
  std::vector<std::uint8_t> broken;         ///< [nnz] bond flags; empty = not stored
};

/// History: one row per time step. Scalar columns by name; reactions per set with
/// `dim` columns.
struct History {
  std::vector<std::string> scalar_names;                 ///< column order
  std::map<std::string, std::vector<double>> scalars;    ///< name -> [T]
  std::map<std::string, std::vector<double>> reactions;  ///< set -> [T*dim]
  int dim = 2;
  Index rows() const;
};

/// Streaming writer. Creates `path + ".tmp"`, writes /model at once, steps as they
/// come, the history at close(); close() flushes and renames to `path`. If the writer
/// is destroyed without close() the temporary file is removed and `path` untouched.
class ResultsWriter {
 public:
  ResultsWriter(const std::string& path, const Model& model, const std::string& resolved_scene);
  ~ResultsWriter();
  ResultsWriter(const ResultsWriter&) = delete;
  ResultsWriter& operator=(const ResultsWriter&) = delete;

  void write_step(const StepData& step);
  void close(const History& history);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Reader: the model, the list of stored steps (sorted by step number), any step's
/// fields on demand, and the history. Every dataset is checked as in read_model().
class ResultsReader {
 public:
  explicit ResultsReader(const std::string& path);
  ~ResultsReader();
  const Model& model() const;
  const std::string& resolved_scene() const;
  std::vector<Index> steps() const;
  StepData read_step(Index step) const;
  History history() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ppm::io
