// Anchor timing: Pinocchio RNEA / CRBA / gravity / RNEA derivatives / ABA / Jacobian / frame
// Jacobian / Coriolis matrix on a URDF robot.
// usage: pin_bench MODEL [FRAME]   (MODEL: dump_model.py's text (FROM_TEXT build) or a URDF;
//                                   FRAME: the frame name of computeFrameJacobian, default the
//                                   model's last frame)
// Prints one line per algorithm: name ns_per_call (median of 7 batches).
#ifdef FROM_TEXT
#include <pinocchio/multibody.hpp>
#include <pinocchio/multibody/joint.hpp>
#include <fstream>
#else
#include <pinocchio/parsers/urdf.hpp>
#endif
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <string>
#include <chrono>
#include <cmath>
#include <algorithm>
#include <cstdio>
#include <vector>
using namespace pinocchio;
template <class F> double time_ns(F f, int n) {
  std::vector<double> v;
  for (int b = 0; b < 7; ++b) {
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) f(i);
    auto t1 = std::chrono::steady_clock::now();
    v.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / n);
  }
  std::sort(v.begin(), v.end());
  return v[3];
}
int main(int argc, char** argv) {
  Model model;
#ifdef FROM_TEXT
  { std::ifstream in(argv[1]); int nj; in >> nj;
    for (int k = 0; k < nj; ++k) {
      int parent; std::string kind; Eigen::Vector3d ax, p, c; Eigen::Matrix3d R; double mass, xx, xy, yy, xz, yz, zz;
      in >> parent >> kind >> ax[0] >> ax[1] >> ax[2];
      for (int r = 0; r < 3; ++r) for (int s = 0; s < 3; ++s) in >> R(r, s);
      in >> p[0] >> p[1] >> p[2] >> mass >> c[0] >> c[1] >> c[2] >> xx >> xy >> yy >> xz >> yz >> zz;
      SE3 M(R, p); JointIndex id;
      const std::string nm = "j" + std::to_string(k);
      if (kind == "R" && ax.isApprox(Eigen::Vector3d::UnitX())) id = model.addJoint(parent, JointModelRX(), M, nm);
      else if (kind == "R" && ax.isApprox(Eigen::Vector3d::UnitY())) id = model.addJoint(parent, JointModelRY(), M, nm);
      else if (kind == "R" && ax.isApprox(Eigen::Vector3d::UnitZ())) id = model.addJoint(parent, JointModelRZ(), M, nm);
      else if (kind == "R") id = model.addJoint(parent, JointModelRevoluteUnaligned(ax), M, nm);
      else id = model.addJoint(parent, JointModelPrismaticUnaligned(ax), M, "j" + std::to_string(k));
      Eigen::Matrix3d In; In << xx, xy, xz, xy, yy, yz, xz, yz, zz;
      model.appendBodyToJoint(id, Inertia(mass, c, In), SE3::Identity());
    }
    int nf = 0; in >> nf;
    for (int k = 0; k < nf; ++k) {
      std::string name; int parent; Eigen::Matrix3d R; Eigen::Vector3d p;
      in >> name >> parent;
      for (int r = 0; r < 3; ++r) for (int s = 0; s < 3; ++s) in >> R(r, s);
      in >> p[0] >> p[1] >> p[2];
      if (!model.existFrame(name)) model.addFrame(Frame(name, (JointIndex)parent, SE3(R, p), OP_FRAME));
    } }
#else
  pinocchio::urdf::buildModel(argv[1], model);
#endif
  Data data(model);
  const int N = 64;
  std::vector<Eigen::VectorXd> qs, vs, as;
  for (int i = 0; i < N; ++i) { qs.push_back(randomConfiguration(model, -Eigen::VectorXd::Ones(model.nq), Eigen::VectorXd::Ones(model.nq)));
    vs.push_back(Eigen::VectorXd::Random(model.nv)); as.push_back(Eigen::VectorXd::Random(model.nv)); }
  int n = 200000; double sink = 0;
  double t_rnea = time_ns([&](int i){ rnea(model, data, qs[i%N], vs[i%N], as[i%N]); sink += data.tau[0]; }, n);
  double t_grav = time_ns([&](int i){ computeGeneralizedGravity(model, data, qs[i%N]); sink += data.g[0]; }, n);
  double t_crba = time_ns([&](int i){ crba(model, data, qs[i%N]); sink += data.M(0,0); }, n);
  double t_chol = time_ns([&](int i){ crba(model, data, qs[i%N]); cholesky::decompose(model, data); sink += data.U(0,0); }, n);
  Eigen::MatrixXd dq(model.nv, model.nv), dv(model.nv, model.nv), da(model.nv, model.nv); dq.setZero(); dv.setZero(); da.setZero();
  double t_drnea = time_ns([&](int i){ computeRNEADerivatives(model, data, qs[i%N], vs[i%N], as[i%N], dq, dv, da); sink += dq(0,0); }, n/4);
  double t_aba = time_ns([&](int i){ aba(model, data, qs[i%N], vs[i%N], as[i%N]); sink += data.ddq[0]; }, n);
  Data::Matrix6x J(6, model.nv); J.setZero();
  const JointIndex last = (JointIndex)(model.njoints - 1);
  double t_jac = time_ns([&](int i){ computeJointJacobian(model, data, qs[i%N], last, J); sink += J(0,0); }, n);
  const FrameIndex fid = (argc > 2 && model.existFrame(argv[2])) ? model.getFrameId(argv[2]) : (FrameIndex)(model.nframes - 1);
  Data::Matrix6x Jf(6, model.nv); Jf.setZero();
  double t_fjac = time_ns([&](int i){ computeFrameJacobian(model, data, qs[i%N], fid, LOCAL_WORLD_ALIGNED, Jf); sink += Jf(0,0); }, n);
  double t_fjac_local = time_ns([&](int i){ computeFrameJacobian(model, data, qs[i%N], fid, LOCAL, Jf); sink += Jf(0,0); }, n);
  double t_cor = time_ns([&](int i){ computeCoriolisMatrix(model, data, qs[i%N], vs[i%N]); sink += data.C(0,0); }, n/4);
  printf("robot %s nq %d nv %d frame %s (joint %d)\n", argv[1], model.nq, model.nv,
         model.frames[fid].name.c_str(), (int)model.frames[fid].parentJoint);
  printf("pinocchio_rnea_ns %.1f\npinocchio_gravity_ns %.1f\npinocchio_crba_ns %.1f\npinocchio_crba_cholesky_ns %.1f\npinocchio_rnea_derivatives_ns %.1f\n", t_rnea, t_grav, t_crba, t_chol, t_drnea);
  printf("pinocchio_aba_ns %.1f\npinocchio_joint_jacobian_ns %.1f\npinocchio_coriolis_matrix_ns %.1f\n", t_aba, t_jac, t_cor);
  printf("pinocchio_frame_jacobian_ns %.1f\npinocchio_frame_jacobian_local_ns %.1f\n", t_fjac, t_fjac_local);
  // Worst-case latency, the shape of flexjoint's examples/latency.rs: a warm-up of a tenth of
  // the calls (at least 1e4), then 1e6 single calls each timed with two clock reads
  // (their own cost is the `timer` line), nearest-rank quantiles.
  {
    const int calls = 1000000;
    std::vector<long long> s; s.reserve(calls);
    auto report = [&](const char* name) {
      std::sort(s.begin(), s.end());
      auto qn = [&](double p) { size_t r = (size_t)std::ceil(p * s.size()); if (r < 1) r = 1; return s[r - 1]; };
      printf("latency %-34s calls %8zu p50 %6lld p99 %6lld p99.9 %6lld p99.99 %6lld max %8lld ns\n", name,
             s.size(), qn(0.5), qn(0.99), qn(0.999), qn(0.9999), s.back());
    };
    auto timed = [&](const char* name, auto f) {
      for (int i = 0; i < std::max(calls / 10, 10000); ++i) f(i & 63);
      s.clear();
      for (int i = 0; i < calls; ++i) {
        auto t0 = std::chrono::steady_clock::now();
        f(i & 63);
        auto t1 = std::chrono::steady_clock::now();
        s.push_back(std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count());
      }
      report(name);
    };
    timed("pinocchio_timer", [&](int) {});
    timed("pinocchio_rnea", [&](int i) { rnea(model, data, qs[i % N], vs[i % N], as[i % N]); sink += data.tau[0]; });
  }
  return sink == 12345.0;
}
