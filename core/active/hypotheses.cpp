#include "core/active/hypotheses.h"

#include <cmath>
#include <limits>
#include <set>

namespace vantage {
namespace {
constexpr double kTwoPi = 6.283185307179586;

std::string Degrees(double rad) {
  const long deg = std::lround(rad * 180.0 / 3.141592653589793);
  return std::to_string(deg);
}
}  // namespace

Mat3 OrientationHypothesis::R_WO() const { return RotationFromYawPitchRoll(yaw_rad, 0.0, roll_rad); }

std::vector<OrientationHypothesis> YawHypotheses(int count) { return YawRollHypotheses(count, 1); }

std::vector<OrientationHypothesis> YawRollHypotheses(int yaw_count, int roll_count) {
  std::vector<OrientationHypothesis> out;
  for (int r = 0; r < roll_count; ++r)
    for (int y = 0; y < yaw_count; ++y) out.push_back({kTwoPi * y / yaw_count, kTwoPi * r / roll_count});
  return out;
}

Status DecisionCosts::Validate() const {
  if (!(lambda >= 0) || !std::isfinite(lambda)) return InvalidArgument("costs.lambda must be finite and >= 0");
  for (double c : {false_positive, false_negative, wrong_orientation})
    if (!(c >= 0) || !std::isfinite(c)) return InvalidArgument("costs: kappa+, kappa- and the orientation cost must be finite and >= 0");
  return Status::Ok();
}

Result<HypothesisSet> HypothesisSet::Create(std::vector<ClassOfInterest> classes, const DecisionCosts& costs) {
  VANTAGE_RETURN_IF_ERROR(costs.Validate());
  if (classes.empty()) return InvalidArgument("hypotheses: at least one class of interest is needed");
  std::set<std::string> seen;
  HypothesisSet set;
  for (size_t c = 0; c < classes.size(); ++c) {
    const ClassOfInterest& cls = classes[c];
    if (cls.model.empty()) return InvalidArgument("hypotheses: classes[" + std::to_string(c) + "].model is empty");
    if (!seen.insert(cls.model).second) return InvalidArgument("hypotheses: class '" + cls.model + "' appears twice");
    if (cls.orientations.empty())
      return InvalidArgument("hypotheses: class '" + cls.model + "' has no orientation hypotheses");
    for (size_t o = 0; o < cls.orientations.size(); ++o) {
      const auto& th = cls.orientations[o];
      if (!std::isfinite(th.yaw_rad) || !std::isfinite(th.roll_rad))
        return InvalidArgument("hypotheses: class '" + cls.model + "' orientation " + std::to_string(o) +
                               " is not finite");
      std::string name = cls.model + "@yaw=" + Degrees(th.yaw_rad);
      if (th.roll_rad != 0.0) name += ",roll=" + Degrees(th.roll_rad);
      set.hypotheses_.push_back({static_cast<int>(c), static_cast<int>(o), name});
    }
  }
  set.hypotheses_.push_back({-1, -1, "not-of-interest"});
  set.classes_ = std::move(classes);
  set.costs_ = costs;
  return set;
}

int HypothesisSet::Index(int class_index, int orientation_index) const {
  if (class_index < 0 || class_index >= static_cast<int>(classes_.size())) return -1;
  if (orientation_index < 0 || orientation_index >= static_cast<int>(classes_[class_index].orientations.size()))
    return -1;
  int h = 0;
  for (int c = 0; c < class_index; ++c) h += static_cast<int>(classes_[c].orientations.size());
  return h + orientation_index;
}

Mat3 HypothesisSet::R_WO(int h) const {
  const Hypothesis& hyp = hypotheses_[h];
  if (hyp.class_index < 0) return Mat3::Identity();
  return classes_[hyp.class_index].orientations[hyp.orientation_index].R_WO();
}

double HypothesisSet::DecisionCost(int decided, int truth) const {
  const Hypothesis& d = hypotheses_[decided];
  const Hypothesis& t = hypotheses_[truth];
  double j = 0.0;
  if (d.class_index == t.class_index) {
    j = (d.orientation_index == t.orientation_index) ? 0.0 : costs_.wrong_orientation;
  } else if (t.class_index < 0) {
    j = costs_.false_positive;   // decided a class of interest, the object is not of interest
  } else {
    j = costs_.false_negative;   // the object is of interest, decided another class or α∅
  }
  return costs_.lambda * j;
}

double HypothesisSet::ExpectedDecisionCost(int decided, const std::vector<double>& belief) const {
  double sum = 0.0;
  for (int h = 0; h < size(); ++h) sum += DecisionCost(decided, h) * belief[h];
  return sum;
}

int HypothesisSet::BestDecision(const std::vector<double>& belief, double* expected_cost) const {
  int best = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int d = 0; d < size(); ++d) {
    const double c = ExpectedDecisionCost(d, belief);
    if (c < best_cost) best_cost = c, best = d;
  }
  if (expected_cost) *expected_cost = best_cost;
  return best;
}

}  // namespace vantage
