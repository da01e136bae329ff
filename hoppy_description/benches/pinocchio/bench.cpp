// Pinocchio (C++ core of the PyPI `pin` wheel, header-only use) computing what one HOPPY
// simulator step needs -- M (CRBA), C dq + G (nonLinearEffects), the toe Jacobian and the
// toe classical acceleration with ddq = 0 (dJ dq), and the 2x4 contact Jacobian rows -- timed
// the same way as ../../examples/bench_step_terms.rs. Built and run by run.sh.
//
// usage: bench MODEL.txt q1 q2 q3 q4 dq1 dq2 dq3 dq4 pfx pfy pfz
// MODEL.txt comes from export_model.py (our URDF, as parsed by Pinocchio's Python binding).

#include <algorithm>
#include <ctime>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <pinocchio/algorithm/compute-all-terms.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

namespace pin = pinocchio;

template <class T> inline void keep(T &x) { asm volatile("" : : "g"(&x) : "memory"); }

static Eigen::Matrix3d read_m3(std::istringstream &in) {
    Eigen::Matrix3d r;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) in >> r(i, j);
    return r;
}

static Eigen::Vector3d read_v3(std::istringstream &in) {
    Eigen::Vector3d v;
    in >> v[0] >> v[1] >> v[2];
    return v;
}

static pin::Model load(const char *path, pin::FrameIndex &toe) {
    pin::Model model;
    std::ifstream file(path);
    if (!file) {
        std::fprintf(stderr, "cannot open %s\n", path);
        std::exit(2);
    }
    std::string line;
    while (std::getline(file, line)) {
        std::istringstream in(line);
        std::string kind, name;
        in >> kind;
        if (kind == "gravity") {
            model.gravity.linear(read_v3(in));
        } else if (kind == "joint") {
            std::string axis;
            int parent;
            in >> name >> axis >> parent;
            Eigen::Matrix3d rot = read_m3(in);
            Eigen::Vector3d trans = read_v3(in);
            double mass;
            in >> mass;
            Eigen::Vector3d lever = read_v3(in);
            Eigen::Matrix3d inertia = read_m3(in);
            pin::SE3 placement(rot, trans);
            pin::JointIndex id;
            if (axis == "X")
                id = model.addJoint(parent, pin::JointModelRX(), placement, name);
            else if (axis == "Y")
                id = model.addJoint(parent, pin::JointModelRY(), placement, name);
            else
                id = model.addJoint(parent, pin::JointModelRZ(), placement, name);
            model.appendBodyToJoint(id, pin::Inertia(mass, lever, inertia), pin::SE3::Identity());
        } else if (kind == "frame") {
            int parent;
            in >> name >> parent;
            Eigen::Matrix3d rot = read_m3(in);
            Eigen::Vector3d trans = read_v3(in);
            toe = model.addFrame(
                pin::Frame(name, parent, 0, pin::SE3(rot, trans), pin::OP_FRAME));
        }
    }
    return model;
}

struct Out {
    Eigen::Matrix<double, 4, 4> M;
    Eigen::Matrix<double, 4, 1> bias;
    Eigen::Matrix<double, 2, 4> Jhc;
    Eigen::Matrix<double, 2, 1> jdq;
};

static double thread_cpu_ns() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec * 1e9 + ts.tv_nsec;
}

struct Timing {
    double wall, cpu;
};

// Median wall-clock and median thread-CPU ns per call of f over `batches` batches of
// `per_batch` calls (the CPU clock excludes time descheduled on a loaded machine).
template <class F> static Timing time_ns(F &&f, int batches, int per_batch) {
    std::vector<double> w, c;
    for (int b = 0; b < batches; ++b) {
        double c0 = thread_cpu_ns();
        auto t0 = std::chrono::steady_clock::now();
        for (int k = 0; k < per_batch; ++k) f();
        auto t1 = std::chrono::steady_clock::now();
        c.push_back((thread_cpu_ns() - c0) / per_batch);
        w.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / per_batch);
    }
    std::nth_element(w.begin(), w.begin() + w.size() / 2, w.end());
    std::nth_element(c.begin(), c.begin() + c.size() / 2, c.end());
    return {w[w.size() / 2], c[c.size() / 2]};
}

int main(int argc, char **argv) {
    if (argc != 13) {
        std::fprintf(stderr, "usage: %s MODEL.txt q(4) dq(4) pf(3)\n", argv[0]);
        return 2;
    }
    pin::FrameIndex toe = 0;
    pin::Model model = load(argv[1], toe);
    pin::Data data(model);
    Eigen::VectorXd q(4), v(4), zero = Eigen::VectorXd::Zero(4);
    for (int i = 0; i < 4; ++i) q[i] = std::atof(argv[2 + i]);
    for (int i = 0; i < 4; ++i) v[i] = std::atof(argv[6 + i]);
    Eigen::Vector3d pf(std::atof(argv[10]), std::atof(argv[11]), std::atof(argv[12]));
    // Contact frame rows (y, z) at touchdown point pf: x radial, z up, y = z x x.
    Eigen::Vector3d x(pf[0], pf[1], 0.0);
    x.normalize();
    Eigen::Matrix<double, 2, 3> rows;
    rows.row(0) = Eigen::Vector3d(-x[1], x[0], 0.0).transpose();
    rows.row(1) = Eigen::Vector3d(0.0, 0.0, 1.0).transpose();
    pin::Data::Matrix6x J(6, 4);
    Out out;

    // (a) the separate algorithms (what the spec's terms map to one by one)
    auto separate = [&]() {
        keep(q);
        pin::crba(model, data, q);
        out.M = data.M.triangularView<Eigen::Upper>();
        out.M.triangularView<Eigen::StrictlyLower>() = out.M.transpose();
        out.bias = pin::nonLinearEffects(model, data, q, v);
        pin::computeJointJacobians(model, data, q);
        J.setZero();
        pin::getFrameJacobian(model, data, toe, pin::LOCAL_WORLD_ALIGNED, J);
        out.Jhc = rows * J.topRows<3>();
        pin::forwardKinematics(model, data, q, v, zero);
        pin::updateFramePlacement(model, data, toe);
        out.jdq = rows *
                  pin::getFrameClassicalAcceleration(model, data, toe, pin::LOCAL_WORLD_ALIGNED)
                      .linear();
        keep(out);
    };
    // (b) computeAllTerms (M, nle, joint Jacobians in one pass) + the second-order kinematics
    auto all_terms = [&]() {
        keep(q);
        pin::computeAllTerms(model, data, q, v);
        out.M = data.M.triangularView<Eigen::Upper>();
        out.M.triangularView<Eigen::StrictlyLower>() = out.M.transpose();
        out.bias = data.nle;
        J.setZero();
        pin::getFrameJacobian(model, data, toe, pin::LOCAL_WORLD_ALIGNED, J);
        out.Jhc = rows * J.topRows<3>();
        pin::forwardKinematics(model, data, q, v, zero);
        pin::updateFramePlacement(model, data, toe);
        out.jdq = rows *
                  pin::getFrameClassicalAcceleration(model, data, toe, pin::LOCAL_WORLD_ALIGNED)
                      .linear();
        keep(out);
    };
    auto crba_only = [&]() { keep(q); pin::crba(model, data, q); keep(data.M); };
    auto nle_only = [&]() { keep(q); pin::nonLinearEffects(model, data, q, v); keep(data.nle); };

    const int batches = 301, per_batch = 2000;
    all_terms();
    Out check_b = out;
    separate();
    double dev = (out.M - check_b.M).cwiseAbs().maxCoeff() +
                 (out.bias - check_b.bias).cwiseAbs().maxCoeff() +
                 (out.Jhc - check_b.Jhc).cwiseAbs().maxCoeff() +
                 (out.jdq - check_b.jdq).cwiseAbs().maxCoeff();
    if (dev > 1e-12) {
        std::fprintf(stderr, "variants disagree by %g\n", dev);
        return 1;
    }
    Timing t_sep = time_ns(separate, batches, per_batch);
    Timing t_all = time_ns(all_terms, batches, per_batch);
    Timing t_crba = time_ns(crba_only, batches, per_batch);
    Timing t_nle = time_ns(nle_only, batches, per_batch);
    Timing best = t_sep.cpu <= t_all.cpu ? t_sep : t_all;
    separate();
    std::printf("pinocchio separate wall_ns %.1f cpu_ns %.1f\n", t_sep.wall, t_sep.cpu);
    std::printf("pinocchio compute_all_terms wall_ns %.1f cpu_ns %.1f\n", t_all.wall, t_all.cpu);
    std::printf("pinocchio crba wall_ns %.1f cpu_ns %.1f\n", t_crba.wall, t_crba.cpu);
    std::printf("pinocchio nle wall_ns %.1f cpu_ns %.1f\n", t_nle.wall, t_nle.cpu);
    std::printf("pinocchio step_terms wall_ns %.1f cpu_ns %.1f\n", best.wall, best.cpu);
    std::printf("values");
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) std::printf(" %.17g", out.M(i, j));
    for (int i = 0; i < 4; ++i) std::printf(" %.17g", out.bias[i]);
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 4; ++j) std::printf(" %.17g", out.Jhc(i, j));
    for (int i = 0; i < 2; ++i) std::printf(" %.17g", out.jdq[i]);
    std::printf("\n");
    return 0;
}
