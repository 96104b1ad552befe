#pragma once
// Terrain classification (DESIGN.md "Classification"): a learned model that
// turns a feature vector into a probability per class (flat, hill,
// obstacles), for whole scans (features from ScanStatistics, after Rekleitis
// et al. 2007, Section 5, who plotted seven of them) and for ground cells
// (class_map.hpp). Pure: Eigen only; JSON parameters for the atlas.
//
// Two model kinds, both small and explainable, fitted on standardised
// features (the training mean and standard deviation of each feature):
//   "logistic"  multinomial logistic regression, L2-penalised, fitted by
//               Newton's method with a backtracking line search from zero
//               weights (a convex problem: the optimum does not depend on
//               any random start);
//   "gaussian"  Gaussian discriminant analysis with one full covariance per
//               class, shrunk toward the identity (regularised QDA).
// trainClassifier picks the kind and its regularisation by k-fold
// cross-validation on the training samples (folds shuffled by the seed) and
// refits the winner on every sample; the cross-validated scores of every
// candidate travel in the model (`selection`) so the choice can be read back.
//
// For plots of decision regions (atlas report): classProbabilities(model, x)
// for any feature vector x in the model's feature order (model.features),
// with model.mean as a neutral value for the features a plot holds fixed.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"
#include "ta/meshing/statistics.hpp"

namespace ta::terrain {

using ClassProbabilities = std::array<double, kTerrainClassCount>;  // flat, hill, obstacles; sum 1

// ---- Scan features -----------------------------------------------------------

// The per-scan features, in order: the paper's seven first (perimeter_m,
// max_elevation_m, effective_range_m, total_area_m2, coverage_pct,
// mean_slope_deg, slope_std_deg), then mean_slope_area_deg,
// slope_std_area_deg, relief_m, projected_area_m2, coverage_max_range_pct,
// steep_area_fraction (share of the 3D area at slopes >= 30 deg, from the
// slope histogram), gentle_area_fraction (slopes < 10 deg),
// perimeter_per_area_m_inv (perimeter_m / total_area_m2: holes and shadows
// per square metre) and area_ratio (total / projected area: how far the
// surface stands up).
const std::vector<std::string>& scanFeatureNames();

// The features of one scan's statistics, in scanFeatureNames() order. Finite
// for any statistics (ratios of a zero area are 0).
Eigen::VectorXd scanFeatures(const meshing::ScanStatistics& statistics);

// ---- Models --------------------------------------------------------------------

enum class ClassifierKind { kLogistic, kGaussian };
const char* classifierKindName(ClassifierKind kind);  // "logistic", "gaussian"

// One cross-validated candidate of the model selection.
struct CandidateScore {
  ClassifierKind kind = ClassifierKind::kLogistic;
  double regularization = 0;  // logistic: L2 weight lambda; gaussian: shrinkage alpha in [0, 1]
  double cv_accuracy = 0;     // share of held-out samples labelled right, over all folds
  double cv_log_loss = 0;     // mean -log p(true class) over held-out samples
};

struct Classifier {
  ClassifierKind kind = ClassifierKind::kLogistic;
  double regularization = 0;
  std::vector<std::string> features;  // names, in the order of the feature vector
  Eigen::VectorXd mean;               // per feature, for standardising: z = (x - mean) / scale
  Eigen::VectorXd scale;              // > 0
  // logistic: kTerrainClassCount x (F + 1), the last column the bias.
  Eigen::MatrixXd weights;
  // gaussian, in standardised space: per class its mean, precision (inverse
  // covariance) and log determinant of the covariance; log priors.
  std::vector<Eigen::VectorXd> class_means;
  std::vector<Eigen::MatrixXd> precisions;
  std::array<double, kTerrainClassCount> log_dets{};
  std::array<double, kTerrainClassCount> log_priors{};
  // How it was chosen and fitted.
  std::vector<CandidateScore> selection;
  std::array<std::size_t, kTerrainClassCount> training_counts{};
  std::uint64_t seed = 0;
  int folds = 0;
};

// The probability of each class for a feature vector in `model.features`
// order (model.features.size() entries; asserts on another size).
// Non-finite features are replaced by the training mean.
ClassProbabilities classProbabilities(const Classifier& model, const Eigen::VectorXd& features);

// The most probable class (the lowest index on a tie).
TerrainClass mostProbable(const ClassProbabilities& p);

struct LabelledSample {
  Eigen::VectorXd features;
  TerrainClass label = TerrainClass::kFlat;
};

struct TrainParams {
  std::uint64_t seed = 1;  // shuffles the cross-validation folds
  int folds = 5;           // 2..20
  // Candidates: every logistic lambda and every gaussian alpha.
  std::vector<double> logistic_l2 = {1e-4, 1e-3, 1e-2, 1e-1};
  std::vector<double> gaussian_shrinkage = {0.05, 0.2, 0.5};
};

// Fits a classifier on `samples` (each with features.size() ==
// feature_names.size()): standardises with the samples' mean and standard
// deviation, scores every candidate of `params` by cross-validation, and
// refits the best (highest accuracy, then lowest log loss, then the order of
// the candidates: logistic first, smaller regularisation first) on all
// samples. Deterministic: the same samples in the same order and the same
// params give the same model bit for bit. Errors (kInvalid, "train"): fewer
// than 2 * folds samples, a class with fewer than 2 samples, a sample of the
// wrong size or with a non-finite feature, bad params.
Result<Classifier> trainClassifier(const std::vector<LabelledSample>& samples,
                                   const std::vector<std::string>& feature_names,
                                   const TrainParams& params);

// ---- The atlas's model: one for scans, one for cells ------------------------------

// Ground-grid settings a cell classifier was trained with (class_map.hpp).
struct CellGridParams {
  double cell_m = 2.0;           // cell side, site frame W
  double min_coverage = 0.25;    // share of a cell a submap must cover to say anything about it
  double neighbourhood_m = 6.0;  // radius of the local-rise feature
};

// Checks ranges: cell_m in [0.25, 20], min_coverage in (0, 1],
// neighbourhood_m in [0, 50]. Errors name the field under `where`.
Status validateCellGridParams(const CellGridParams& params, const std::string& where = "cells");

struct TerrainModel {
  Classifier scan;  // features: scanFeatureNames()
  bool has_cells = false;
  Classifier cell;  // features: cellFeatureNames() (class_map.hpp)
  CellGridParams cell_grid;
  std::string note;  // how it was trained (campaigns, seeds)
};

// Per-scan class and probabilities from a scan's statistics.
struct ScanClassification {
  TerrainClass terrain_class = TerrainClass::kFlat;
  ClassProbabilities probability{};
};
ScanClassification classifyScan(const TerrainModel& model,
                                const meshing::ScanStatistics& statistics);

// The model as JSON: {"format": "terrain-atlas class model", "format_version":
// 1, "note", "scan": {classifier}, "cells": {classifier, "grid": {...}}?}, a
// classifier being {"kind", "regularization", "features", "mean", "scale",
// "weights" | "class_means" + "precisions" + "log_dets" + "log_priors",
// "selection", "training_counts", "seed", "folds"}. Numbers are written in
// their shortest round-trip form, so parseTerrainModel gives the model back
// exactly.
std::string writeTerrainModel(const TerrainModel& model);

// Parses and checks a model: JSON nesting, every field's type and size,
// finite numbers, scale > 0, and feature names equal to this program's
// (scanFeatureNames / cellFeatureNames; another list is kUnsupported, so a
// model from a program with other features is refused, not misread). Errors
// name the field ("model.scan.weights").
Result<TerrainModel> parseTerrainModel(std::string_view json);

// The default model shipped with the program (meshing/terrain/models/default_model.json,
// made by `atlas train`, see docs/BENCHMARKS.md "Classification"), embedded at
// build time. Its text, and the model parsed.
std::string_view defaultTerrainModelJson();
Result<TerrainModel> defaultTerrainModel();
// The shipped default's revision, one up each time default_model.json is
// retrained: an atlas whose active model is an older shipped default gets
// this one as its next version and re-labels its submaps at open
// (storage's installDefaultModel). 2: coverage_pct as the union of the
// triangles inside the viewable sector.
inline constexpr int kDefaultModelRevision = 2;

}  // namespace ta::terrain
