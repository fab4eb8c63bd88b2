// Constant-velocity Kalman filter on a box, as in SORT/DeepSORT.
//
// State x = (cx, cy, a, h, vcx, vcy, va, vh): box centre, aspect ratio
// a = w / h, height, and their velocities in units per frame. Measurement
// z = (cx, cy, a, h). Process and measurement noise scale with the box height
// (DeepSORT's choice), so the filter behaves the same for near and far people.
//
// Part of a target's state (pipeline/targets/): the lifecycles predict and
// correct it, the similarity gates on the predicted box.
#pragma once

#include <Eigen/Core>

#include "core/box.h"
#include "core/options.h"

namespace cuetrack {

using KalmanVector = Eigen::Matrix<double, 8, 1>;
using KalmanMatrix = Eigen::Matrix<double, 8, 8>;

struct KalmanState {
  KalmanVector mean = KalmanVector::Zero();
  KalmanMatrix cov = KalmanMatrix::Identity();
  // The box of the mean state (left/top/width/height); empty when h <= 0.
  Box box() const;
};

struct KalmanParams {
  double std_weight_position = 1.0 / 20.0;
  double std_weight_velocity = 1.0 / 160.0;

  template <class V>
  void visit(V& v) {
    v.field("std_position", std_weight_position, greater_than(0), "Kalman position noise, relative to box height");
    v.field("std_velocity", std_weight_velocity, greater_than(0), "Kalman velocity noise, relative to box height");
  }
  bool operator==(const KalmanParams&) const = default;
};

class KalmanBoxFilter {
 public:
  KalmanBoxFilter() = default;
  explicit KalmanBoxFilter(const KalmanParams& p) : p_(p) {}

  // A new state at the measurement, zero velocity, wide velocity uncertainty.
  // Precondition: b.w > 0, b.h > 0 and finite (the caller filters bad boxes).
  KalmanState initiate(const Box& b) const;
  // One frame ahead. The height never becomes non-positive: when the
  // extrapolation would shrink it below 1 px the height velocity is zeroed.
  void predict(KalmanState& s) const;
  // Corrects the state with a measured box (same precondition as initiate).
  void update(KalmanState& s, const Box& b) const;
  // Squared Mahalanobis distance of a measured box from the state's predicted
  // measurement; chi-square with 4 degrees of freedom (95%: 9.4877).
  double gating_distance(const KalmanState& s, const Box& b) const;

  static constexpr double kChi2Gate95 = 9.4877;

 private:
  KalmanParams p_;
};

}  // namespace cuetrack
