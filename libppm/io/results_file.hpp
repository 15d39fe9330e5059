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

/// The full solver state at a step boundary, stored under /checkpoint so a run can
/// continue bitwise-identically (`ppm-solve --restart`). The simulation decides the
/// content; io stores named arrays and scalars as they are.
struct CheckpointData {
  std::map<std::string, std::vector<double>> reals;
  std::map<std::string, std::vector<std::uint8_t>> flags;
  std::map<std::string, double> scalars;
  std::string note;  ///< why it was written: "periodic", "interrupted", a failure report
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

  /// Continues a results file that holds a checkpoint (--restart): `path` is copied to
  /// the temporary name and opened for appending; its /history and /checkpoint are
  /// replaced at the next checkpoint or close(). Steps after `last_step` are dropped.
  static std::unique_ptr<ResultsWriter> resume(const std::string& path, Index last_step);

  void write_step(const StepData& step);

  /// Makes the file at `path` a complete results file of the run so far, with the
  /// history and the checkpoint: writes both into the temporary file, closes it, copies
  /// it to `path + ".part"`, renames that onto `path` (atomic: a reader or a kill at any
  /// moment sees the previous or the new checkpoint, never half of one) and reopens the
  /// temporary file to go on.
  void checkpoint(const History& history, const CheckpointData& state);

  void close(const History& history);

 private:
  ResultsWriter() = default;
  void check_history(const History& history) const;
  void write_history(const History& history);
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
  bool has_checkpoint() const;
  CheckpointData checkpoint() const;  ///< InputError when there is none

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ppm::io
