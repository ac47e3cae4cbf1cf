// Small random problems of the zoo (zoo.hpp).

#include "formulation/zoo/zoo.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace nscd::zoo {

LocalProblem random_dense(int contacts, double mu, double skew, std::mt19937& rng) {
  std::normal_distribution<double> normal;
  const int m = 2 * contacts;
  const Eigen::MatrixXd B = Eigen::MatrixXd::NullaryExpr(m, m, [&] { return normal(rng); });
  Eigen::MatrixXd W = B * B.transpose() / m + Eigen::MatrixXd::Identity(m, m);
  if (skew != 0.0) {
    const Eigen::MatrixXd C = Eigen::MatrixXd::NullaryExpr(m, m, [&] { return normal(rng); });
    W += skew * (C - C.transpose()) / std::sqrt(m);
  }
  LocalProblem p;
  p.dimension = 2;
  p.W = W.sparseView();
  p.q = Vector::NullaryExpr(m, [&] { return normal(rng); });
  for (int a = 0; a < contacts; ++a) p.q[2 * a] -= 1.0;
  p.mu = Vector::Constant(contacts, mu);
  return p;
}

LocalProblem overflowing() {
  LocalProblem p;
  p.dimension = 2;
  p.W = (1e-300 * Eigen::MatrixXd::Identity(2, 2)).sparseView();
  p.q = Vector(2);
  p.q << -1e300, 0.0;
  p.mu = Vector::Constant(1, 0.5);
  return p;
}

}  // namespace nscd::zoo
