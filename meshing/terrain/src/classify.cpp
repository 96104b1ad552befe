// Terrain classifiers (classify.hpp): features, training with model
// selection by cross-validation, probabilities, and the JSON form.
#include "ta/terrain/classify.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>

#include "ta/formats/json_limits.hpp"
#include "ta/terrain/class_map.hpp"

namespace ta::terrain {

std::string_view
defaultTerrainModelText();  // generated from meshing/terrain/models/default_model.json

namespace {

constexpr int K = kTerrainClassCount;
constexpr double kSteepDeg = 30.0;
constexpr double kGentleDeg = 10.0;

// ---- Standardising -------------------------------------------------------------

Eigen::VectorXd standardised(const Classifier& m, const Eigen::VectorXd& x) {
  Eigen::VectorXd z(x.size());
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double v = std::isfinite(x[i]) ? x[i] : m.mean[i];
    z[i] = (v - m.mean[i]) / m.scale[i];
  }
  return z;
}

ClassProbabilities softmax(const std::array<double, K>& score) {
  const double top = *std::max_element(score.begin(), score.end());
  ClassProbabilities p{};
  double sum = 0;
  for (int k = 0; k < K; ++k) sum += (p[k] = std::exp(score[k] - top));
  for (double& v : p) v /= sum;
  return p;
}

// Probabilities from an already standardised vector.
ClassProbabilities probabilitiesOf(const Classifier& m, const Eigen::VectorXd& z) {
  std::array<double, K> score{};
  const Eigen::Index f = z.size();
  if (m.kind == ClassifierKind::kLogistic) {
    for (int k = 0; k < K; ++k) score[k] = m.weights.row(k).head(f).dot(z) + m.weights(k, f);
  } else {
    for (int k = 0; k < K; ++k) {
      const Eigen::VectorXd d = z - m.class_means[k];
      score[k] = m.log_priors[k] - 0.5 * m.log_dets[k] - 0.5 * d.dot(m.precisions[k] * d);
    }
  }
  return softmax(score);
}

// ---- Fitting on standardised data ------------------------------------------------

// Multinomial logistic regression: minimises
//   (1/n) sum_i -log p(y_i | z_i) + (lambda / 2) |W without bias|^2
// by Newton's method with backtracking; the bias gets a tiny ridge so the
// Hessian stays definite (softmax weights are otherwise defined up to a shift).
void fitLogistic(Classifier& m, const Eigen::MatrixXd& Z, const std::vector<int>& y,
                 double lambda) {
  const Eigen::Index n = Z.rows(), f = Z.cols(), d = f + 1, p = K * d;
  Eigen::MatrixXd X(n, d);
  X << Z, Eigen::VectorXd::Ones(n);
  Eigen::VectorXd w = Eigen::VectorXd::Zero(p);  // class-major: w[k * d + j]
  auto ridge = [&](Eigen::Index j) { return j < f ? lambda : 1e-8; };
  auto objective = [&](const Eigen::VectorXd& v) {
    double loss = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      std::array<double, K> s{};
      for (int k = 0; k < K; ++k) s[k] = X.row(i).dot(v.segment(k * d, d));
      const double top = *std::max_element(s.begin(), s.end());
      double sum = 0;
      for (double e : s) sum += std::exp(e - top);
      loss += top + std::log(sum) - s[y[i]];
    }
    loss /= static_cast<double>(n);
    for (int k = 0; k < K; ++k)
      for (Eigen::Index j = 0; j < d; ++j) loss += 0.5 * ridge(j) * v[k * d + j] * v[k * d + j];
    return loss;
  };
  double current = objective(w);
  for (int iter = 0; iter < 100; ++iter) {
    Eigen::VectorXd g = Eigen::VectorXd::Zero(p);
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(p, p);
    for (Eigen::Index i = 0; i < n; ++i) {
      std::array<double, K> s{};
      for (int k = 0; k < K; ++k) s[k] = X.row(i).dot(w.segment(k * d, d));
      const ClassProbabilities pr = softmax(s);
      const Eigen::RowVectorXd xi = X.row(i);
      const Eigen::MatrixXd xx = xi.transpose() * xi;
      for (int k = 0; k < K; ++k) {
        g.segment(k * d, d) += (pr[k] - (y[i] == k ? 1.0 : 0.0)) * xi.transpose();
        for (int l = 0; l < K; ++l) {
          const double c = pr[k] * ((k == l ? 1.0 : 0.0) - pr[l]);
          H.block(k * d, l * d, d, d) += c * xx;
        }
      }
    }
    g /= static_cast<double>(n);
    H /= static_cast<double>(n);
    for (int k = 0; k < K; ++k) {
      for (Eigen::Index j = 0; j < d; ++j) {
        g[k * d + j] += ridge(j) * w[k * d + j];
        H(k * d + j, k * d + j) += ridge(j);
      }
    }
    if (g.norm() < 1e-10) break;
    const Eigen::VectorXd step = H.ldlt().solve(-g);
    double t = 1.0;
    double next = objective(w + t * step);
    while (next > current + 1e-4 * t * g.dot(step) && t > 1e-10) {
      t *= 0.5;
      next = objective(w + t * step);
    }
    w += t * step;
    const double gain = current - next;
    current = next;
    if (t * step.norm() < 1e-10 || gain < 1e-14) break;
  }
  m.weights.resize(K, d);
  for (int k = 0; k < K; ++k) m.weights.row(k) = w.segment(k * d, d).transpose();
}

// Regularised QDA: per class mean and covariance (1 - alpha) S_k + alpha I.
void fitGaussian(Classifier& m, const Eigen::MatrixXd& Z, const std::vector<int>& y, double alpha) {
  const Eigen::Index n = Z.rows(), f = Z.cols();
  m.class_means.assign(K, Eigen::VectorXd::Zero(f));
  m.precisions.assign(K, Eigen::MatrixXd::Identity(f, f));
  std::array<double, K> count{};
  for (Eigen::Index i = 0; i < n; ++i) {
    m.class_means[y[i]] += Z.row(i).transpose();
    count[y[i]] += 1;
  }
  for (int k = 0; k < K; ++k) {
    if (count[k] > 0) m.class_means[k] /= count[k];
    Eigen::MatrixXd S = Eigen::MatrixXd::Zero(f, f);
    for (Eigen::Index i = 0; i < n; ++i) {
      if (y[i] != k) continue;
      const Eigen::VectorXd dz = Z.row(i).transpose() - m.class_means[k];
      S += dz * dz.transpose();
    }
    if (count[k] > 1) S /= count[k] - 1;
    const Eigen::MatrixXd cov = (1 - alpha) * S + alpha * Eigen::MatrixXd::Identity(f, f);
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(cov);
    m.precisions[k] = ldlt.solve(Eigen::MatrixXd::Identity(f, f));
    m.log_dets[k] = ldlt.vectorD().array().max(1e-300).log().sum();
    m.log_priors[k] = std::log(std::max(count[k], 0.5) / static_cast<double>(n));
  }
}

void fit(Classifier& m, const Eigen::MatrixXd& Z, const std::vector<int>& y) {
  if (m.kind == ClassifierKind::kLogistic) {
    fitLogistic(m, Z, y, m.regularization);
  } else {
    fitGaussian(m, Z, y, m.regularization);
  }
}

// Stratified folds: each class's samples shuffled by the seed (Fisher-Yates
// on mt19937_64, whose output the standard fixes) and dealt round-robin.
std::vector<int> foldsOf(const std::vector<int>& y, int folds, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<int> fold(y.size(), 0);
  int next = 0;
  for (int k = 0; k < K; ++k) {
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < y.size(); ++i)
      if (y[i] == k) idx.push_back(i);
    for (std::size_t i = idx.size(); i > 1; --i) std::swap(idx[i - 1], idx[rng() % i]);
    for (std::size_t i : idx) fold[i] = next++ % folds;
  }
  return fold;
}

}  // namespace

// ---- Features ------------------------------------------------------------------

const std::vector<std::string>& scanFeatureNames() {
  static const std::vector<std::string> kNames = {"perimeter_m",
                                                  "max_elevation_m",
                                                  "effective_range_m",
                                                  "total_area_m2",
                                                  "coverage_pct",
                                                  "mean_slope_deg",
                                                  "slope_std_deg",
                                                  "mean_slope_area_deg",
                                                  "slope_std_area_deg",
                                                  "relief_m",
                                                  "projected_area_m2",
                                                  "coverage_max_range_pct",
                                                  "steep_area_fraction",
                                                  "gentle_area_fraction",
                                                  "perimeter_per_area_m_inv",
                                                  "area_ratio"};
  return kNames;
}

Eigen::VectorXd scanFeatures(const meshing::ScanStatistics& s) {
  double steep = 0, gentle = 0;
  const auto& h = s.slope_histogram;
  for (std::size_t b = 0; b < h.area_fraction.size(); ++b) {
    const double lo = static_cast<double>(b) * h.bin_deg;
    if (lo >= kSteepDeg - 1e-9) steep += h.area_fraction[b];
    if (lo + h.bin_deg <= kGentleDeg + 1e-9) gentle += h.area_fraction[b];
  }
  Eigen::VectorXd x(16);
  x << s.perimeter_m, s.max_elevation_m, s.effective_range_m, s.total_area_m2, s.coverage_pct,
      s.mean_slope_deg, s.slope_std_deg, s.mean_slope_area_deg, s.slope_std_area_deg, s.relief_m,
      s.projected_area_m2, s.coverage_max_range_pct, steep, gentle,
      s.total_area_m2 > 0 ? s.perimeter_m / s.total_area_m2 : 0.0,
      s.projected_area_m2 > 0 ? s.total_area_m2 / s.projected_area_m2 : 0.0;
  for (Eigen::Index i = 0; i < x.size(); ++i)
    if (!std::isfinite(x[i])) x[i] = 0;
  return x;
}

// ---- Models --------------------------------------------------------------------

const char* classifierKindName(ClassifierKind kind) {
  return kind == ClassifierKind::kLogistic ? "logistic" : "gaussian";
}

ClassProbabilities classProbabilities(const Classifier& model, const Eigen::VectorXd& features) {
  assert(static_cast<std::size_t>(features.size()) == model.features.size());
  return probabilitiesOf(model, standardised(model, features));
}

TerrainClass mostProbable(const ClassProbabilities& p) {
  return static_cast<TerrainClass>(std::max_element(p.begin(), p.end()) - p.begin());
}

Result<Classifier> trainClassifier(const std::vector<LabelledSample>& samples,
                                   const std::vector<std::string>& feature_names,
                                   const TrainParams& params) {
  if (params.folds < 2 || params.folds > 20)
    return Error::invalid("train.folds", "must be within 2..20");
  if (params.logistic_l2.empty() && params.gaussian_shrinkage.empty()) {
    return Error::invalid("train", "no candidate models");
  }
  for (double l : params.logistic_l2)
    if (!(l > 0 && l < 1e6))
      return Error::invalid("train.logistic_l2", "each must be within (0, 1e6)");
  for (double a : params.gaussian_shrinkage)
    if (!(a > 0 && a <= 1))
      return Error::invalid("train.gaussian_shrinkage", "each must be within (0, 1]");
  const std::size_t n = samples.size();
  const Eigen::Index f = static_cast<Eigen::Index>(feature_names.size());
  if (f == 0) return Error::invalid("train", "no features");
  if (n < static_cast<std::size_t>(2 * params.folds)) {
    return Error::invalid("train", "needs at least " + std::to_string(2 * params.folds) +
                                       " samples, got " + std::to_string(n));
  }
  Classifier base;
  base.features = feature_names;
  std::vector<int> y(n);
  Eigen::MatrixXd X(static_cast<Eigen::Index>(n), f);
  for (std::size_t i = 0; i < n; ++i) {
    if (samples[i].features.size() != f) {
      return Error::invalid("train", "sample " + std::to_string(i) + " has " +
                                         std::to_string(samples[i].features.size()) +
                                         " features, not " + std::to_string(f));
    }
    if (!samples[i].features.allFinite()) {
      return Error::invalid("train", "sample " + std::to_string(i) + " has a non-finite feature");
    }
    X.row(static_cast<Eigen::Index>(i)) = samples[i].features.transpose();
    y[i] = static_cast<int>(samples[i].label);
    ++base.training_counts[y[i]];
  }
  for (int k = 0; k < K; ++k) {
    if (base.training_counts[k] < 2) {
      return Error::invalid("train", std::string("class ") +
                                         terrainClassName(static_cast<TerrainClass>(k)) +
                                         " has fewer than 2 samples");
    }
  }
  base.mean = X.colwise().mean().transpose();
  base.scale.resize(f);
  for (Eigen::Index j = 0; j < f; ++j) {
    const double sd =
        std::sqrt((X.col(j).array() - base.mean[j]).square().sum() / static_cast<double>(n));
    base.scale[j] = sd > 1e-12 * std::max(1.0, std::abs(base.mean[j])) ? sd : 1.0;
  }
  const Eigen::MatrixXd Z =
      (X.rowwise() - base.mean.transpose()).array().rowwise() / base.scale.transpose().array();
  base.seed = params.seed;
  base.folds = params.folds;

  std::vector<CandidateScore> candidates;
  for (double l : params.logistic_l2) candidates.push_back({ClassifierKind::kLogistic, l, 0, 0});
  for (double a : params.gaussian_shrinkage)
    candidates.push_back({ClassifierKind::kGaussian, a, 0, 0});
  const std::vector<int> fold = foldsOf(y, params.folds, params.seed);
  for (CandidateScore& c : candidates) {
    std::size_t right = 0;
    double loss = 0;
    for (int held = 0; held < params.folds; ++held) {
      std::vector<Eigen::Index> train_rows;
      std::vector<int> train_y;
      for (std::size_t i = 0; i < n; ++i) {
        if (fold[i] == held) continue;
        train_rows.push_back(static_cast<Eigen::Index>(i));
        train_y.push_back(y[i]);
      }
      Eigen::MatrixXd Zt(static_cast<Eigen::Index>(train_rows.size()), f);
      for (std::size_t r = 0; r < train_rows.size(); ++r)
        Zt.row(static_cast<Eigen::Index>(r)) = Z.row(train_rows[r]);
      Classifier m = base;
      m.kind = c.kind;
      m.regularization = c.regularization;
      fit(m, Zt, train_y);
      for (std::size_t i = 0; i < n; ++i) {
        if (fold[i] != held) continue;
        const ClassProbabilities p =
            probabilitiesOf(m, Z.row(static_cast<Eigen::Index>(i)).transpose());
        if (static_cast<int>(mostProbable(p)) == y[i]) ++right;
        loss -= std::log(std::max(p[y[i]], 1e-300));
      }
    }
    c.cv_accuracy = static_cast<double>(right) / static_cast<double>(n);
    c.cv_log_loss = loss / static_cast<double>(n);
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i < candidates.size(); ++i) {
    const auto& a = candidates[i];
    const auto& b = candidates[best];
    if (a.cv_accuracy > b.cv_accuracy ||
        (a.cv_accuracy == b.cv_accuracy && a.cv_log_loss < b.cv_log_loss)) {
      best = i;
    }
  }
  Classifier out = base;
  out.kind = candidates[best].kind;
  out.regularization = candidates[best].regularization;
  out.selection = candidates;
  fit(out, Z, y);
  return out;
}

Status validateCellGridParams(const CellGridParams& p, const std::string& where) {
  if (!(p.cell_m >= 0.25 && p.cell_m <= 20))
    return Error::invalid(where + ".cell_m", "must be within [0.25, 20] m");
  if (!(p.min_coverage > 0 && p.min_coverage <= 1)) {
    return Error::invalid(where + ".min_coverage", "must be within (0, 1]");
  }
  if (!(p.neighbourhood_m >= 0 && p.neighbourhood_m <= 50)) {
    return Error::invalid(where + ".neighbourhood_m", "must be within [0, 50] m");
  }
  return {};
}

ScanClassification classifyScan(const TerrainModel& model,
                                const meshing::ScanStatistics& statistics) {
  ScanClassification c;
  c.probability = classProbabilities(model.scan, scanFeatures(statistics));
  c.terrain_class = mostProbable(c.probability);
  return c;
}

// ---- JSON --------------------------------------------------------------------------

namespace {

using nlohmann::json;
constexpr const char* kFormat = "terrain-atlas class model";

json vectorJson(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

json matrixJson(const Eigen::MatrixXd& m) {
  json a = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) a.push_back(vectorJson(m.row(r).transpose()));
  return a;
}

json classifierJson(const Classifier& m) {
  json j;
  j["kind"] = classifierKindName(m.kind);
  j["regularization"] = m.regularization;
  j["features"] = m.features;
  j["mean"] = vectorJson(m.mean);
  j["scale"] = vectorJson(m.scale);
  if (m.kind == ClassifierKind::kLogistic) {
    j["weights"] = matrixJson(m.weights);
  } else {
    json means = json::array(), precisions = json::array();
    for (int k = 0; k < K; ++k) {
      means.push_back(vectorJson(m.class_means[k]));
      precisions.push_back(matrixJson(m.precisions[k]));
    }
    j["class_means"] = std::move(means);
    j["precisions"] = std::move(precisions);
    j["log_dets"] = m.log_dets;
    j["log_priors"] = m.log_priors;
  }
  json sel = json::array();
  for (const auto& c : m.selection) {
    sel.push_back({{"kind", classifierKindName(c.kind)},
                   {"regularization", c.regularization},
                   {"cv_accuracy", c.cv_accuracy},
                   {"cv_log_loss", c.cv_log_loss}});
  }
  j["selection"] = std::move(sel);
  j["training_counts"] = m.training_counts;
  j["seed"] = m.seed;
  j["folds"] = m.folds;
  return j;
}

// Reading, with the field path in every error.
struct Reader {
  std::string where;

  Result<const json*> field(const json& obj, const char* key) const {
    const auto it = obj.find(key);
    if (it == obj.end()) return Error::invalid(where + "." + key, "required");
    return &*it;
  }
  Result<double> number(const json& obj, const char* key) const {
    TA_ASSIGN_OR_RETURN(const json* v, field(obj, key));
    if (!v->is_number()) return Error::invalid(where + "." + key, "must be a number");
    const double d = v->get<double>();
    if (!std::isfinite(d)) return Error::invalid(where + "." + key, "must be finite");
    return d;
  }
  Result<Eigen::VectorXd> vector(const json& v, std::size_t n, const std::string& path) const {
    if (!v.is_array() || v.size() != n) {
      return Error::invalid(path, "must be an array of " + std::to_string(n) + " numbers");
    }
    Eigen::VectorXd out(static_cast<Eigen::Index>(n));
    for (std::size_t i = 0; i < n; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) {
        return Error::invalid(path + "[" + std::to_string(i) + "]", "must be a finite number");
      }
      out[static_cast<Eigen::Index>(i)] = v[i].get<double>();
    }
    return out;
  }
  Result<Eigen::MatrixXd> matrix(const json& v, std::size_t rows, std::size_t cols,
                                 const std::string& path) const {
    if (!v.is_array() || v.size() != rows) {
      return Error::invalid(path, "must be an array of " + std::to_string(rows) + " rows");
    }
    Eigen::MatrixXd out(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
    for (std::size_t r = 0; r < rows; ++r) {
      TA_ASSIGN_OR_RETURN(const Eigen::VectorXd row,
                          vector(v[r], cols, path + "[" + std::to_string(r) + "]"));
      out.row(static_cast<Eigen::Index>(r)) = row.transpose();
    }
    return out;
  }
};

Result<Classifier> parseClassifier(const json& j, const std::string& where,
                                   const std::vector<std::string>& expected_features) {
  if (!j.is_object()) return Error::invalid(where, "must be an object");
  const Reader rd{where};
  Classifier m;
  TA_ASSIGN_OR_RETURN(const json* kind, rd.field(j, "kind"));
  if (*kind == "logistic") {
    m.kind = ClassifierKind::kLogistic;
  } else if (*kind == "gaussian") {
    m.kind = ClassifierKind::kGaussian;
  } else {
    return Error::invalid(where + ".kind", "must be \"logistic\" or \"gaussian\"");
  }
  TA_ASSIGN_OR_RETURN(m.regularization, rd.number(j, "regularization"));
  TA_ASSIGN_OR_RETURN(const json* features, rd.field(j, "features"));
  if (!features->is_array())
    return Error::invalid(where + ".features", "must be an array of names");
  for (const auto& name : *features) {
    if (!name.is_string()) return Error::invalid(where + ".features", "must be an array of names");
    m.features.push_back(name.get<std::string>());
  }
  if (m.features != expected_features) {
    return Error::unsupported(where + ".features",
                              "this program's features are different (the model was made "
                              "by another version; retrain it with atlas train)");
  }
  const std::size_t f = m.features.size();
  TA_ASSIGN_OR_RETURN(const json* mean, rd.field(j, "mean"));
  TA_ASSIGN_OR_RETURN(m.mean, rd.vector(*mean, f, where + ".mean"));
  TA_ASSIGN_OR_RETURN(const json* scale, rd.field(j, "scale"));
  TA_ASSIGN_OR_RETURN(m.scale, rd.vector(*scale, f, where + ".scale"));
  if (!(m.scale.array() > 0).all())
    return Error::invalid(where + ".scale", "every scale must be > 0");
  if (m.kind == ClassifierKind::kLogistic) {
    TA_ASSIGN_OR_RETURN(const json* w, rd.field(j, "weights"));
    TA_ASSIGN_OR_RETURN(m.weights, rd.matrix(*w, K, f + 1, where + ".weights"));
  } else {
    TA_ASSIGN_OR_RETURN(const json* means, rd.field(j, "class_means"));
    TA_ASSIGN_OR_RETURN(const json* precisions, rd.field(j, "precisions"));
    TA_ASSIGN_OR_RETURN(const json* log_dets, rd.field(j, "log_dets"));
    TA_ASSIGN_OR_RETURN(const json* log_priors, rd.field(j, "log_priors"));
    if (!means->is_array() || means->size() != K)
      return Error::invalid(where + ".class_means", "must hold 3 vectors");
    if (!precisions->is_array() || precisions->size() != K) {
      return Error::invalid(where + ".precisions", "must hold 3 matrices");
    }
    TA_ASSIGN_OR_RETURN(const Eigen::VectorXd ld, rd.vector(*log_dets, K, where + ".log_dets"));
    TA_ASSIGN_OR_RETURN(const Eigen::VectorXd lp, rd.vector(*log_priors, K, where + ".log_priors"));
    for (int k = 0; k < K; ++k) {
      const std::string i = "[" + std::to_string(k) + "]";
      TA_ASSIGN_OR_RETURN(Eigen::VectorXd mu,
                          rd.vector((*means)[k], f, where + ".class_means" + i));
      TA_ASSIGN_OR_RETURN(Eigen::MatrixXd pr,
                          rd.matrix((*precisions)[k], f, f, where + ".precisions" + i));
      m.class_means.push_back(std::move(mu));
      m.precisions.push_back(std::move(pr));
      m.log_dets[k] = ld[k];
      m.log_priors[k] = lp[k];
    }
  }
  // Bookkeeping: optional, so a hand-made model needs only the numbers.
  if (const auto sel = j.find("selection"); sel != j.end() && sel->is_array()) {
    for (const auto& c : *sel) {
      if (!c.is_object()) continue;
      // json::value() throws on a type mismatch: read each key by hand.
      auto num = [&](const char* key) {
        const auto it = c.find(key);
        return it != c.end() && it->is_number() ? it->get<double>() : 0.0;
      };
      CandidateScore s;
      const auto k = c.find("kind");
      s.kind =
          k != c.end() && *k == "gaussian" ? ClassifierKind::kGaussian : ClassifierKind::kLogistic;
      s.regularization = num("regularization");
      s.cv_accuracy = num("cv_accuracy");
      s.cv_log_loss = num("cv_log_loss");
      m.selection.push_back(s);
    }
  }
  if (const auto tc = j.find("training_counts");
      tc != j.end() && tc->is_array() && tc->size() == K) {
    for (int k = 0; k < K; ++k) {
      if ((*tc)[k].is_number_unsigned()) m.training_counts[k] = (*tc)[k].get<std::size_t>();
    }
  }
  if (const auto s = j.find("seed"); s != j.end() && s->is_number_unsigned())
    m.seed = s->get<std::uint64_t>();
  if (const auto s = j.find("folds"); s != j.end() && s->is_number_integer())
    m.folds = s->get<int>();
  return m;
}

}  // namespace

std::string writeTerrainModel(const TerrainModel& model) {
  json j;
  j["format"] = kFormat;
  j["format_version"] = 1;
  j["note"] = model.note;
  j["scan"] = classifierJson(model.scan);
  if (model.has_cells) {
    json c = classifierJson(model.cell);
    c["grid"] = {{"cell_m", model.cell_grid.cell_m},
                 {"min_coverage", model.cell_grid.min_coverage},
                 {"neighbourhood_m", model.cell_grid.neighbourhood_m}};
    j["cells"] = std::move(c);
  }
  // nlohmann writes doubles in their shortest exact form: parse gives them back bit for bit.
  return j.dump(1) + "\n";
}

Result<TerrainModel> parseTerrainModel(std::string_view text) {
  TA_RETURN_IF_ERROR(formats::checkJsonNesting(text, "model"));
  const json j = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return Error::invalid("model", "not valid JSON");
  if (!j.is_object()) return Error::invalid("model", "must be a JSON object");
  if (const auto f = j.find("format"); f == j.end() || *f != kFormat) {
    return Error::invalid("model.format", std::string("must be \"") + kFormat + "\"");
  }
  const auto version = j.find("format_version");
  if (version == j.end() || !version->is_number_integer()) {
    return Error::invalid("model.format_version", "required: a whole number");
  }
  if (version->get<int>() != 1) {
    return Error::unsupported(
        "model.format_version",
        "version " + std::to_string(version->get<int>()) + " is not 1; upgrade terrain-atlas");
  }
  TerrainModel m;
  if (const auto note = j.find("note"); note != j.end() && note->is_string())
    m.note = note->get<std::string>();
  const auto scan = j.find("scan");
  if (scan == j.end()) return Error::invalid("model.scan", "required");
  TA_ASSIGN_OR_RETURN(m.scan, parseClassifier(*scan, "model.scan", scanFeatureNames()));
  if (const auto cells = j.find("cells"); cells != j.end() && !cells->is_null()) {
    TA_ASSIGN_OR_RETURN(m.cell, parseClassifier(*cells, "model.cells", cellFeatureNames()));
    const auto grid = cells->find("grid");
    if (grid == cells->end() || !grid->is_object())
      return Error::invalid("model.cells.grid", "required: an object");
    const Reader rd{"model.cells.grid"};
    TA_ASSIGN_OR_RETURN(m.cell_grid.cell_m, rd.number(*grid, "cell_m"));
    TA_ASSIGN_OR_RETURN(m.cell_grid.min_coverage, rd.number(*grid, "min_coverage"));
    TA_ASSIGN_OR_RETURN(m.cell_grid.neighbourhood_m, rd.number(*grid, "neighbourhood_m"));
    TA_RETURN_IF_ERROR(validateCellGridParams(m.cell_grid, "model.cells.grid"));
    m.has_cells = true;
  }
  return m;
}

std::string_view defaultTerrainModelJson() {
  return defaultTerrainModelText();
}

Result<TerrainModel> defaultTerrainModel() {
  auto m = parseTerrainModel(defaultTerrainModelText());
  if (!m.ok()) {
    Error e = std::move(m).takeError();
    e.where = "default model: " + e.where;
    return e;
  }
  return m;
}

}  // namespace ta::terrain
