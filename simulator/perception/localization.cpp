#include "simulator/perception/localization.h"

#include <cholmod.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include <Eigen/Dense>

#include "simulator/model/kinematics.h"

namespace restock::simulator::perception {

using SimTK::Rotation;
using SimTK::Transform;
using SimTK::Vec3;

namespace {

double cpu_ms() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

bool finite(const Transform& X) {
  for (int r = 0; r < 3; ++r) {
    if (!std::isfinite(X.p()[r])) return false;
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(X.R().asMat33()(r, c))) return false;
  }
  return true;
}

Eigen::Matrix3d to_eigen(const SimTK::Mat33& m) {
  Eigen::Matrix3d out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out(r, c) = m(r, c);
  return out;
}

}  // namespace

double planar_yaw(const Rotation& rotation) {
  const SimTK::Mat33& R = rotation.asMat33();
  // Upright: the normal (z) is level within 45 degrees; else the image's up (y) is.
  const int axis = std::abs(R(2, 2)) < std::cos(SimTK::Pi / 4) ? 2 : 1;
  return std::atan2(R(1, axis), R(0, axis));
}

SightingNoise sighting_noise(const Transform& pose_base_camera, const Transform& pose_base_tag, double size_m,
                             const LocalizerOptions& o) {
  const Transform X_BO = pose_base_camera * Transform(rotation_link_optical());
  const Vec3 t = ~X_BO * pose_base_tag.p();
  const double d = std::max(t.norm(), 1e-3);
  const Vec3 u = t / d;
  const Vec3 normal = ~X_BO.R() * (pose_base_tag.R() * Vec3(0, 0, 1));
  // Seen nearly edge-on a tag's corners are badly placed; beyond ~80 degrees the model stops.
  const double cos_incidence = std::max(0.17, -SimTK::dot(normal, u));
  const double lateral = o.pixel_sigma_px * d / o.focal_px;
  const double along = o.pixel_sigma_px * d * d / (o.focal_px * size_m * cos_incidence);
  // In the optical frame: lateral across the line of sight, `along` on it; then in base_link.
  const Eigen::Vector3d ray(u[0], u[1], u[2]);
  const Eigen::Matrix3d sigma_optical =
      lateral * lateral * (Eigen::Matrix3d::Identity() - ray * ray.transpose()) + along * along * ray * ray.transpose();
  const Eigen::Matrix3d R = to_eigen(X_BO.R().asMat33());
  const Eigen::Matrix3d sigma_base =
      R * sigma_optical * R.transpose() + o.sighting_floor_m * o.sighting_floor_m * Eigen::Matrix3d::Identity();
  SightingNoise out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out.position_covariance_base(r, c) = sigma_base(r, c);
  out.yaw_sigma_rad = o.yaw_factor * o.pixel_sigma_px * d / (o.focal_px * size_m) + o.sighting_floor_rad;
  return out;
}

std::optional<Transform> pose_base_camera(const world::Scene& scene, const SimTK::State& state,
                                          const world::SceneRobot& robot, const std::string& camera_link) {
  if (robot.base_joint < 0) return std::nullopt;
  const model::Link* base = robot.model.link(robot.model.joints[robot.base_joint].child_link);
  const std::optional<Transform> camera = pose_ground_camera(scene, state, robot, camera_link);
  if (!base || !camera) return std::nullopt;
  return ~model::pose_ground_link(scene.matter, state, *base) * *camera;
}

PlanarPose pose_ground_base(const world::Scene& scene, const SimTK::State& state, const world::SceneRobot& robot) {
  const model::Link* base = robot.model.link(robot.model.joints[robot.base_joint].child_link);
  const Transform X = model::pose_ground_link(scene.matter, state, *base);
  return {X.p()[0], X.p()[1], std::atan2(X.R().asMat33()(1, 0), X.R().asMat33()(0, 0))};
}

// ---------------------------------------------------------------------------------------------
// The graph

namespace {

using Vector4 = Eigen::Matrix<double, 4, 1>;
using Jacobian = Eigen::Matrix<double, 4, 3>;

struct Node {
  bool tag = false;
  int id = -1;  // a tag node's tag id
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
};

/// One factor: a residual of 3 (prior, between) or 4 (landmark) rows on one or two nodes.
struct Factor {
  enum class Kind { Prior, Between, Landmark } kind = Kind::Prior;
  int a = -1, b = -1;
  bool robust = false;
  Vector4 z = Vector4::Zero();  // prior: mean; between: b in a's frame; landmark: (tag in base, yaw)
  Eigen::Vector4d landmark = Eigen::Vector4d::Zero();  // landmark: its (x, y, z, yaw) in ground
  Eigen::Matrix4d information = Eigen::Matrix4d::Zero();
  int dim() const { return kind == Kind::Landmark ? 4 : 3; }
  // Blocks of the normal equations this factor adds to (indices into Impl::blocks).
  int block_aa = -1, block_bb = -1, block_ab = -1;
};

/// Residual and Jacobians of a factor at the nodes' values.
void linearize(const Factor& f, const std::vector<Node>& nodes, Vector4& r, Jacobian& Ja, Jacobian& Jb) {
  r.setZero();
  Ja.setZero();
  Jb.setZero();
  const Eigen::Vector3d& xa = nodes[f.a].x;
  if (f.kind == Factor::Kind::Prior) {
    r.head<3>() = xa - f.z.head<3>();
    r[2] = wrap_angle(r[2]);
    Ja.topRows<3>().setIdentity();
    return;
  }
  const double c = std::cos(xa[2]), s = std::sin(xa[2]);
  // Point p (ground) in a's frame: R_a^T (p - t_a), and its derivatives.
  auto in_a = [&](double px, double py, int yaw_row) {
    const double dx = px - xa[0], dy = py - xa[1];
    r[0] = c * dx + s * dy - f.z[0];
    r[1] = -s * dx + c * dy - f.z[1];
    Ja(0, 0) = -c, Ja(0, 1) = -s, Ja(0, 2) = -s * dx + c * dy;
    Ja(1, 0) = s, Ja(1, 1) = -c, Ja(1, 2) = -c * dx - s * dy;
    Ja(yaw_row, 2) = -1;
  };
  if (f.kind == Factor::Kind::Between) {
    const Eigen::Vector3d& xb = nodes[f.b].x;
    in_a(xb[0], xb[1], 2);
    r[2] = wrap_angle(xb[2] - xa[2] - f.z[2]);
    Jb(0, 0) = c, Jb(0, 1) = s, Jb(1, 0) = -s, Jb(1, 1) = c, Jb(2, 2) = 1;
  } else {
    in_a(f.landmark[0], f.landmark[1], 3);
    r[2] = f.landmark[2] - f.z[2];  // the height: no function of the base, but correlated with x, y
    r[3] = wrap_angle(f.landmark[3] - xa[2] - f.z[3]);
  }
}

/// Weight of a robust factor (Huber) for the squared whitened residual e2, and its cost.
std::pair<double, double> huber(double e2, double k, bool robust) {
  if (!robust || k <= 0 || e2 <= k * k) return {1.0, 0.5 * e2};
  const double e = std::sqrt(e2);
  return {k / e, k * e - 0.5 * k * k};
}

}  // namespace

struct Localizer::Impl {
  std::vector<Landmark> landmarks;
  LocalizerOptions options;
  std::vector<Node> nodes;
  std::vector<Factor> factors;
  std::vector<int> base_nodes;       // node index of each base node, in order
  std::vector<PlanarPose> readings;  // the odometry reading of each base node
  std::map<int, int> tag_nodes;      // tag id -> node
  int landmark_sightings = 0, tag_sightings = 0;

  // The normal equations' pattern (upper triangle, 3 x 3 blocks) and its symbolic factor.
  bool structure_changed = true;
  std::vector<std::pair<int, int>> block_pairs;  // (row block, column block), row <= column
  std::vector<Eigen::Matrix3d> blocks;           // their values
  std::vector<std::vector<int>> column_blocks;   // per column block: its blocks, by row
  cholmod_common common;
  cholmod_sparse* A = nullptr;
  cholmod_factor* L = nullptr;
  int analyses = 0, factorizations = 0;
  bool robust = true;  // evaluate() applies the Huber kernel to sightings

  Impl() { cholmod_start(&common); }
  ~Impl() {
    if (L) cholmod_free_factor(&L, &common);
    if (A) cholmod_free_sparse(&A, &common);
    cholmod_finish(&common);
  }

  void build_structure() {
    std::map<std::pair<int, int>, int> index;
    block_pairs.clear();
    auto block = [&](int r, int c) {
      if (r > c) std::swap(r, c);
      auto [it, added] = index.emplace(std::pair{r, c}, static_cast<int>(block_pairs.size()));
      if (added) block_pairs.emplace_back(r, c);
      return it->second;
    };
    for (int i = 0; i < static_cast<int>(nodes.size()); ++i) block(i, i);
    for (auto& f : factors) {
      f.block_aa = block(f.a, f.a);
      if (f.b >= 0) f.block_bb = block(f.b, f.b), f.block_ab = block(f.a, f.b);
    }
    blocks.assign(block_pairs.size(), Eigen::Matrix3d::Zero());
    const int n = static_cast<int>(nodes.size());
    column_blocks.assign(n, {});
    for (int k = 0; k < static_cast<int>(block_pairs.size()); ++k) column_blocks[block_pairs[k].second].push_back(k);
    for (auto& column : column_blocks)
      std::sort(column.begin(), column.end(),
                [&](int x, int y) { return block_pairs[x].first < block_pairs[y].first; });
    std::size_t nnz = 0;
    for (int j = 0; j < n; ++j)
      for (int k : column_blocks[j]) nnz += block_pairs[k].first < j ? 9 : 6;
    if (A) cholmod_free_sparse(&A, &common);
    A = cholmod_allocate_sparse(3 * n, 3 * n, nnz, 1, 1, 1, CHOLMOD_REAL, &common);
    int* p = static_cast<int*>(A->p);
    int* rows = static_cast<int*>(A->i);
    int at = 0;
    for (int j = 0; j < n; ++j)
      for (int cc = 0; cc < 3; ++cc) {
        p[3 * j + cc] = at;
        for (int k : column_blocks[j]) {
          const int i = block_pairs[k].first;
          const int last = i < j ? 2 : cc;
          for (int rr = 0; rr <= last; ++rr) rows[at++] = 3 * i + rr;
        }
      }
    p[3 * n] = at;
    if (L) cholmod_free_factor(&L, &common);
    L = cholmod_analyze(A, &common);
    ++analyses;
    structure_changed = false;
  }

  /// Robust cost at the nodes' values; with `normal`, also the normal equations (blocks, g).
  double evaluate(Eigen::VectorXd* g) {
    double cost = 0;
    if (g) {
      g->setZero(3 * static_cast<int>(nodes.size()));
      for (auto& b : blocks) b.setZero();
    }
    Vector4 r;
    Jacobian Ja, Jb;
    for (const auto& f : factors) {
      linearize(f, nodes, r, Ja, Jb);
      const double e2 = r.dot(f.information * r);
      const auto [w, rho] = huber(e2, options.huber_k, robust && f.robust);
      cost += rho;
      if (!g) continue;
      const Eigen::Matrix4d W = w * f.information;
      const Eigen::Matrix<double, 3, 4> JaW = Ja.transpose() * W;
      blocks[f.block_aa] += JaW * Ja;
      g->segment<3>(3 * f.a) += JaW * r;
      if (f.b >= 0) {
        const Eigen::Matrix<double, 3, 4> JbW = Jb.transpose() * W;
        blocks[f.block_bb] += JbW * Jb;
        // Block (min, max): J_min^T W J_max.
        blocks[f.block_ab] += f.a < f.b ? Eigen::Matrix3d(JaW * Jb) : Eigen::Matrix3d(JbW * Ja);
        g->segment<3>(3 * f.b) += JbW * r;
      }
    }
    return cost;
  }

  /// Levenberg-Marquardt from the nodes' values: the iterations taken, or -1 when the normal
  /// equations cannot be solved.
  int minimize(bool robust_kernel, int max_iterations) {
    robust = robust_kernel;
    const int n = static_cast<int>(nodes.size());
    Eigen::VectorXd g;
    double cost = evaluate(&g), lambda = 1e-6;
    int iterations = 0;
    while (iterations < max_iterations) {
      ++iterations;
      bool accepted = false;
      double step = 0, new_cost = cost;
      const std::vector<Node> before = nodes;
      for (int attempt = 0; attempt < 12 && !accepted; ++attempt) {
        if (!factorize(lambda)) {
          lambda = std::max(lambda * 10, 1e-6);
          continue;
        }
        const Eigen::VectorXd delta = solve(-g);
        if (!delta.allFinite()) return -1;
        for (int i = 0; i < n; ++i) {
          nodes[i].x = before[i].x + delta.segment<3>(3 * i);
          nodes[i].x[2] = wrap_angle(nodes[i].x[2]);
        }
        new_cost = evaluate(nullptr);
        if (new_cost <= cost) {
          accepted = true;
          step = delta.lpNorm<Eigen::Infinity>();
          lambda = std::max(lambda / 10, 1e-12);
        } else {
          nodes = before;
          lambda *= 10;
        }
      }
      if (!accepted) break;  // no step lowers the cost: at the minimum to rounding
      const double decrease = cost - new_cost;
      cost = evaluate(&g);
      if (step < 1e-9 || decrease <= 1e-12 * std::max(1.0, cost)) break;
    }
    return iterations;
  }

  /// Writes the blocks into A, the diagonal raised by lambda times itself (Marquardt), and
  /// factorises; false when the matrix is not positive definite.
  bool factorize(double lambda) {
    const int n = static_cast<int>(nodes.size());
    double* x = static_cast<double*>(A->x);
    int at = 0;
    for (int j = 0; j < n; ++j)
      for (int cc = 0; cc < 3; ++cc)
        for (int k : column_blocks[j]) {
          const int i = block_pairs[k].first;
          const int last = i < j ? 2 : cc;
          for (int rr = 0; rr <= last; ++rr) {
            double v = blocks[k](rr, cc);
            if (i == j && rr == cc) v += lambda * std::max(v, 1e-9);
            x[at++] = v;
          }
        }
    cholmod_factorize(A, L, &common);
    ++factorizations;
    return common.status == CHOLMOD_OK && L->minor == L->n;
  }

  /// Solves A X = B (B: 3n rows, `columns` columns, column-major).
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B) {
    cholmod_dense* b = cholmod_allocate_dense(B.rows(), B.cols(), B.rows(), CHOLMOD_REAL, &common);
    std::copy(B.data(), B.data() + B.size(), static_cast<double*>(b->x));
    cholmod_dense* x = cholmod_solve(CHOLMOD_A, L, b, &common);
    Eigen::MatrixXd out(B.rows(), B.cols());
    if (x) std::copy(static_cast<double*>(x->x), static_cast<double*>(x->x) + out.size(), out.data());
    if (!x) out.setConstant(std::nan(""));
    cholmod_free_dense(&b, &common);
    if (x) cholmod_free_dense(&x, &common);
    return out;
  }

  void add(Factor f) {
    factors.push_back(std::move(f));
    structure_changed = true;
  }
};

Localizer::Localizer(std::vector<Landmark> landmarks, const LocalizerOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->landmarks = std::move(landmarks);
  impl_->options = options;
}
Localizer::~Localizer() = default;
Localizer::Localizer(Localizer&&) noexcept = default;
Localizer& Localizer::operator=(Localizer&&) noexcept = default;

int Localizer::base_nodes() const { return static_cast<int>(impl_->base_nodes.size()); }
int Localizer::landmark_sightings() const { return impl_->landmark_sightings; }
const std::vector<Landmark>& Localizer::landmarks() const { return impl_->landmarks; }
const LocalizerOptions& Localizer::options() const { return impl_->options; }

int Localizer::add_odometry(const PlanarPose& reading, double travelled_m) {
  Impl& m = *impl_;
  const LocalizerOptions& o = m.options;
  Node node;
  node.x = Eigen::Vector3d(reading.x_m, reading.y_m, reading.yaw_rad);
  Factor f;
  if (m.base_nodes.empty()) {
    f.kind = Factor::Kind::Prior;
    f.a = static_cast<int>(m.nodes.size());
    f.z.head<3>() = node.x;
    f.information.topLeftCorner<3, 3>() =
        Eigen::Vector3d(1 / (o.prior_sigma_m * o.prior_sigma_m), 1 / (o.prior_sigma_m * o.prior_sigma_m),
                        1 / (o.prior_sigma_rad * o.prior_sigma_rad))
            .asDiagonal();
  } else {
    // Start from the previous node's estimate moved as the odometry says.
    const int previous = m.base_nodes.back();
    const PlanarPose d = between(m.readings.back(), reading);
    const Eigen::Vector3d& xp = m.nodes[previous].x;
    const PlanarPose start = compose({xp[0], xp[1], xp[2]}, d);
    node.x = Eigen::Vector3d(start.x_m, start.y_m, start.yaw_rad);
    const double distance = travelled_m >= 0 ? travelled_m : std::hypot(d.x_m, d.y_m);
    const double sigma_m = o.odometry_sigma_m + o.odometry_sigma_m_per_m * distance;
    const double sigma_rad = o.odometry_sigma_rad + o.odometry_sigma_rad_per_m * distance +
                             o.odometry_sigma_rad_per_rad * std::abs(d.yaw_rad);
    f.kind = Factor::Kind::Between;
    f.a = previous;
    f.b = static_cast<int>(m.nodes.size());
    f.z.head<3>() = Eigen::Vector3d(d.x_m, d.y_m, d.yaw_rad);
    f.information.topLeftCorner<3, 3>() =
        Eigen::Vector3d(1 / (sigma_m * sigma_m), 1 / (sigma_m * sigma_m), 1 / (sigma_rad * sigma_rad)).asDiagonal();
  }
  m.nodes.push_back(node);
  m.base_nodes.push_back(static_cast<int>(m.nodes.size()) - 1);
  m.readings.push_back(reading);
  m.add(std::move(f));
  return static_cast<int>(m.base_nodes.size()) - 1;
}

bool Localizer::add_sighting(const Detection& detection, const Transform& pose_base_camera) {
  if (!finite(pose_base_camera) || !finite(detection.pose_camera_tag)) return false;
  const Transform pose_base_tag = pose_base_camera * Transform(rotation_link_optical()) * detection.pose_camera_tag;
  const Landmark* landmark = find_landmark(impl_->landmarks, detection.id);
  const double size = landmark ? landmark->size_m : impl_->options.product_tag_size_m;
  return add_sighting(detection.id, pose_base_tag,
                      sighting_noise(pose_base_camera, pose_base_tag, size, impl_->options));
}

int Localizer::add_sightings(const std::vector<Detection>& detections, const Transform& pose_base_camera) {
  int added = 0;
  for (const auto& d : detections) added += add_sighting(d, pose_base_camera) ? 1 : 0;
  return added;
}

bool Localizer::add_sighting(int id, const Transform& pose_base_tag, const SightingNoise& noise) {
  Impl& m = *impl_;
  if (m.base_nodes.empty() || !finite(pose_base_tag) || !(noise.yaw_sigma_rad > 0)) return false;
  const Eigen::Matrix3d covariance = to_eigen(noise.position_covariance_base);
  if (!covariance.allFinite() || covariance.llt().info() != Eigen::Success) return false;
  const Landmark* landmark = find_landmark(m.landmarks, id);
  if (!landmark && !m.options.unknown_tags) return false;
  const double yaw = planar_yaw(pose_base_tag.R());
  const Vec3& p = pose_base_tag.p();
  Factor f;
  f.robust = true;
  f.a = m.base_nodes.back();
  const double yaw_information = 1 / (noise.yaw_sigma_rad * noise.yaw_sigma_rad);
  if (landmark) {
    f.kind = Factor::Kind::Landmark;
    const Transform& X = landmark->pose_ground_tag;
    f.landmark = Eigen::Vector4d(X.p()[0], X.p()[1], X.p()[2], planar_yaw(X.R()));
    f.z = Vector4(p[0], p[1], p[2], yaw);
    f.information.topLeftCorner<3, 3>() = covariance.inverse();
    f.information(3, 3) = yaw_information;
    ++m.landmark_sightings;
  } else {
    auto [it, added] = m.tag_nodes.emplace(id, static_cast<int>(m.nodes.size()));
    if (added) {
      const Eigen::Vector3d& xb = m.nodes[f.a].x;
      const PlanarPose start = compose({xb[0], xb[1], xb[2]}, {p[0], p[1], yaw});
      Node node;
      node.tag = true;
      node.id = id;
      node.x = Eigen::Vector3d(start.x_m, start.y_m, start.yaw_rad);
      m.nodes.push_back(node);
    }
    f.kind = Factor::Kind::Between;
    f.b = it->second;
    f.z.head<3>() = Eigen::Vector3d(p[0], p[1], yaw);
    // The tag's height is unknown here: the planar position's marginal covariance.
    f.information.topLeftCorner<2, 2>() = covariance.topLeftCorner<2, 2>().inverse();
    f.information(2, 2) = yaw_information;
    ++m.tag_sightings;
  }
  m.add(std::move(f));
  return true;
}

std::optional<BaseEstimate> Localizer::estimate() {
  Impl& m = *impl_;
  if (m.base_nodes.empty() || m.landmark_sightings == 0) return std::nullopt;
  const double start_ms = cpu_ms();
  m.factorizations = 0;
  if (m.structure_changed) m.build_structure();
  if (!m.L) return std::nullopt;
  // Least squares first, then with the robust kernel from there: from a poor start (odometry
  // that drifted far) every sighting is an "outlier" to Huber, whose down-weighting would make
  // the odometry win and convergence crawl.
  const int plain = m.minimize(false, m.options.max_iterations);
  if (plain < 0) return std::nullopt;
  const int robust = m.options.huber_k > 0 ? m.minimize(true, m.options.max_iterations) : 0;
  if (robust < 0) return std::nullopt;
  const int iterations = plain + robust;
  const double cost = m.evaluate(nullptr);
  const int n = static_cast<int>(m.nodes.size());
  // Covariance of the latest base node: its 3 x 3 block of the inverse of the (undamped) normal
  // equations at the solution.
  if (!m.factorize(0)) return std::nullopt;
  const int latest = m.base_nodes.back();
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(3 * n, 3);
  E.block<3, 3>(3 * latest, 0).setIdentity();
  const Eigen::MatrixXd X = m.solve(E);
  const Eigen::Matrix3d covariance = X.block<3, 3>(3 * latest, 0);
  if (!covariance.allFinite()) return std::nullopt;

  BaseEstimate out;
  const Eigen::Vector3d& x = m.nodes[latest].x;
  out.pose_ground_base = {x[0], x[1], x[2]};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out.covariance(r, c) = 0.5 * (covariance(r, c) + covariance(c, r));
  out.pose_ground_odometry = compose(out.pose_ground_base, inverse(m.readings.back()));
  out.base_nodes = static_cast<int>(m.base_nodes.size());
  out.landmark_sightings = m.landmark_sightings;
  out.tag_sightings = m.tag_sightings;
  out.iterations = iterations;
  out.cost = cost;
  out.analyses = m.analyses;
  out.factorizations = m.factorizations;
  out.solve_ms = cpu_ms() - start_ms;
  return out;
}

std::optional<PlanarPose> Localizer::tag_pose(int id) const {
  auto it = impl_->tag_nodes.find(id);
  if (it == impl_->tag_nodes.end()) return std::nullopt;
  const Eigen::Vector3d& x = impl_->nodes[it->second].x;
  return PlanarPose{x[0], x[1], x[2]};
}

}  // namespace restock::simulator::perception
