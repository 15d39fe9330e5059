// Scene geometry section -> Model (design §5): lattice points, layers, regions, node
// sets, families and pre-cut bonds. One implementation, used by ppm-pre and the tests;
// CAD domains (gmsh) come through the CadBackend that geometry/ provides.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "io/model_file.hpp"
#include "io/scene.hpp"

namespace ppm::simulation {

/// What geometry/ adds for gmsh domains: the points inside a CAD domain, the points
/// near a gmsh physical group, and crack geometry from physical curves/surfaces.
struct CadBackend {
  std::function<discretization::Points(const io::Scene&)> fill_domain;
  std::function<std::vector<Index>(const io::Scene&, const discretization::Points&,
                                   const std::string& physical)>
      physical_set;
  std::function<discretization::Crack(const io::Scene&, const std::string& physical)>
      physical_crack;
};

/// Counts reported by ppm-pre.
struct ModelSummary {
  Index points = 0, bonds = 0;
  Index min_neighbors = 0, max_neighbors = 0;
  double mean_neighbors = 0.0;
  std::vector<std::pair<std::string, Index>> cut_per_crack;
  std::vector<std::pair<std::string, Index>> set_sizes;
};

/// Builds the model. Throws InputError (naming scene keys) for an empty node set, a
/// gmsh domain without a CadBackend, a crack outside the domain, etc.
io::Model build_model(const io::Scene& scene, const CadBackend* cad = nullptr);

ModelSummary summarize(const io::Model& model);

/// Checks that a model read from disk fits the scene (dimension, spacing, horizon,
/// every set the boundary conditions name) — InputError otherwise.
void check_model_against_scene(const io::Model& model, const io::Scene& scene,
                               const std::string& model_path);

}  // namespace ppm::simulation
