#include "pipeline/targets/kalman.h"

#include <Eigen/Cholesky>

namespace cuetrack {
namespace {

using Vec4 = Eigen::Matrix<double, 4, 1>;
using Mat4 = Eigen::Matrix<double, 4, 4>;
using Mat48 = Eigen::Matrix<double, 4, 8>;

Vec4 measure(const Box& b) { return Vec4(b.cx(), b.cy(), b.w / b.h, b.h); }

// Observation model H = [I4 0].
Mat48 observation() {
  Mat48 h = Mat48::Zero();
  h.block<4, 4>(0, 0).setIdentity();
  return h;
}

}  // namespace

Box KalmanState::box() const {
  const double h = mean(3), w = mean(2) * h;
  if (!(h > 0) || !(w > 0)) return Box{mean(0), mean(1), 0, 0};
  return Box{mean(0) - 0.5 * w, mean(1) - 0.5 * h, w, h};
}

KalmanState KalmanBoxFilter::initiate(const Box& b) const {
  KalmanState s;
  s.mean.setZero();
  s.mean.head<4>() = measure(b);
  const double h = b.h, sp = p_.std_weight_position, sv = p_.std_weight_velocity;
  KalmanVector sd;
  sd << 2 * sp * h, 2 * sp * h, 1e-2, 2 * sp * h, 10 * sv * h, 10 * sv * h, 1e-5, 10 * sv * h;
  s.cov = sd.array().square().matrix().asDiagonal();
  return s;
}

void KalmanBoxFilter::predict(KalmanState& s) const {
  const double h = s.mean(3), sp = p_.std_weight_position, sv = p_.std_weight_velocity;
  KalmanVector sd;
  sd << sp * h, sp * h, 1e-2, sp * h, sv * h, sv * h, 1e-5, sv * h;
  // F = [I I; 0 I]: written out to avoid 8x8 products.
  s.mean.head<4>() += s.mean.tail<4>();
  if (s.mean(3) < 1.0) {
    s.mean(3) = 1.0;
    s.mean(7) = 0;
  }
  if (s.mean(2) < 1e-3) {
    s.mean(2) = 1e-3;
    s.mean(6) = 0;
  }
  // P' = F P F^T + Q with F = [I I; 0 I].
  KalmanMatrix& P = s.cov;
  const Eigen::Matrix4d A = P.block<4, 4>(0, 0), B = P.block<4, 4>(0, 4), C = P.block<4, 4>(4, 0),
                        D = P.block<4, 4>(4, 4);
  P.block<4, 4>(0, 0) = A + B + C + D;
  P.block<4, 4>(0, 4) = B + D;
  P.block<4, 4>(4, 0) = C + D;
  P.diagonal() += sd.array().square().matrix();
}

void KalmanBoxFilter::update(KalmanState& s, const Box& b) const {
  const double h = s.mean(3), sp = p_.std_weight_position;
  Vec4 r;
  r << sp * h, sp * h, 1e-1, sp * h;
  const Mat48 H = observation();
  const Mat4 S = H * s.cov * H.transpose() + Mat4(r.array().square().matrix().asDiagonal());
  const Eigen::Matrix<double, 8, 4> PHt = s.cov * H.transpose();
  // K = P H^T S^-1, via Cholesky of the (symmetric positive definite) S.
  const Eigen::LLT<Mat4> llt(S);
  const Eigen::Matrix<double, 8, 4> K = llt.solve(PHt.transpose()).transpose();
  const Vec4 innovation = measure(b) - s.mean.head<4>();
  s.mean += K * innovation;
  s.cov -= K * S * K.transpose();
  s.cov = 0.5 * (s.cov + s.cov.transpose()).eval();  // keep it symmetric against rounding drift
}

double KalmanBoxFilter::gating_distance(const KalmanState& s, const Box& b) const {
  const double h = s.mean(3), sp = p_.std_weight_position;
  Vec4 r;
  r << sp * h, sp * h, 1e-1, sp * h;
  const Mat4 S = s.cov.block<4, 4>(0, 0) + Mat4(r.array().square().matrix().asDiagonal());
  const Vec4 d = measure(b) - s.mean.head<4>();
  const Eigen::LLT<Mat4> llt(S);
  const Vec4 z = llt.matrixL().solve(d);
  return z.squaredNorm();
}

}  // namespace cuetrack
