#include "ta/storage/quantization_share.hpp"

namespace ta::storage {

Status validateQuantizationShare(double share) {
  if (!(share > 0 && share <= kMaxQuantizationShare)) {
    return Error::invalid("quantization_share", "must be within (0, 0.5]");
  }
  return {};
}

double quantizationBudgetM(double share, double budget_m) {
  return share * budget_m;
}

Status validateReservedError(double reserved_error_m, double max_error_m,
                             const std::string& where) {
  if (!(reserved_error_m > 0 && reserved_error_m <= kMaxQuantizationShare * max_error_m)) {
    return Error::invalid(
        where,
        "must be within (0, 0.5 x max_error_m]: it is the share of max_error_m left for "
        "Draco quantization");
  }
  return {};
}

}  // namespace ta::storage
