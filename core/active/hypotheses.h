#pragma once
// Hypotheses about one object and the cost of deciding among them
// (dissertation sec. 5.3.2, eq. 5.7).
//
// For every class of interest α ∈ I there is a small set of discrete
// orientations R_α ⊂ SO(3) (the object's rotation in the world/table frame W);
// a dummy class α∅ with a single dummy orientation stands for "not of
// interest". The sensor decides among
//   H(α∅, θ∅): the object is none of the classes of interest,
//   H(α, θ):   the object is of class α with orientation θ ∈ R_α.
// Choosing H(α̂, θ̂) when H(α, θ) is true costs λ·j_D with
//   j_D = k(θ̂, θ)  if α̂ = α        (orientation cost; 0/1 by default)
//         κ+        if α̂ ∈ I, α ∉ I (false positive)
//         κ−        if α̂ ≠ α, α ∈ I (false negative or wrong class)
// and 0 for the correct choice (eq. 5.7: 0/1 costs, λ = 75).

#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/geometry/pose.h"

namespace vantage {

// One orientation hypothesis: R_WO = Rz(yaw) · Rx(roll) (radians).
struct OrientationHypothesis {
  double yaw_rad = 0.0;
  double roll_rad = 0.0;
  Mat3 R_WO() const;
};

struct ClassOfInterest {
  std::string model;                                // database model name
  std::vector<OrientationHypothesis> orientations;  // R_α; at least one
};

// `count` yaws evenly spaced from 0 (0°, 60°, ... for 6), roll 0.
std::vector<OrientationHypothesis> YawHypotheses(int count);
// yaw_count × roll_count combinations, both evenly spaced over a full turn.
std::vector<OrientationHypothesis> YawRollHypotheses(int yaw_count, int roll_count);

struct DecisionCosts {
  double lambda = 75.0;                // λ: weight of the decision cost against movement (eq. 5.7)
  double false_positive = 1.0;         // κ+
  double false_negative = 1.0;         // κ−
  double wrong_orientation = 1.0;      // k(θ̂, θ) for θ̂ ≠ θ (0/1 orientation cost)
  Status Validate() const;
};

struct Hypothesis {
  int class_index = -1;        // into HypothesisSet::classes(); −1 = not of interest (α∅)
  int orientation_index = -1;  // into that class's orientations; −1 for α∅
  std::string name;            // "handlebottle@yaw=60" or "not-of-interest"
};

class HypothesisSet {
 public:
  // The hypotheses are ordered class by class, orientation by orientation,
  // and "not of interest" last. INVALID_ARGUMENT for an empty class list, a
  // class without orientations, a repeated class or bad costs.
  static Result<HypothesisSet> Create(std::vector<ClassOfInterest> classes, const DecisionCosts& costs = {});

  int size() const { return static_cast<int>(hypotheses_.size()); }
  const Hypothesis& hypothesis(int h) const { return hypotheses_[h]; }
  const std::vector<ClassOfInterest>& classes() const { return classes_; }
  const DecisionCosts& costs() const { return costs_; }
  int not_of_interest() const { return size() - 1; }
  // Index of (class, orientation); −1 if out of range.
  int Index(int class_index, int orientation_index) const;
  // R_WO of a hypothesis of interest (identity for α∅).
  Mat3 R_WO(int h) const;

  // λ · j_D(decided, truth).
  double DecisionCost(int decided, int truth) const;
  // Σ_h λ j_D(decided, h) p(h): the expected cost of deciding now.
  double ExpectedDecisionCost(int decided, const std::vector<double>& belief) const;
  // The decision with the lowest expected cost (ties: lowest index) and its cost.
  int BestDecision(const std::vector<double>& belief, double* expected_cost = nullptr) const;

 private:
  std::vector<ClassOfInterest> classes_;
  std::vector<Hypothesis> hypotheses_;
  DecisionCosts costs_;
};

}  // namespace vantage
