// C++ smoke test of the iorac C interface: the header compiles as C++, a controller is made
// from the scenario text (TOML) and from the files, RAII owns the handles, a step gives a
// finite torque that matches between the two, and errors come back as codes with messages.
//
// Build (from the repository root, after `cargo build --release -p iorac-ffi`):
//   g++ -std=c++17 -O2 -Icrates/iorac-ffi/include crates/iorac-ffi/examples/smoke.cpp
//       target/release/libiorac_ffi.a -lpthread -ldl -lm -o target/iorac_smoke
//   target/iorac_smoke scenarios/fig2.toml
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "iorac.h"

namespace {

struct ControllerDeleter {
    void operator()(IoracController *c) const { iorac_controller_destroy(c); }
};
using Controller = std::unique_ptr<IoracController, ControllerDeleter>;

int passes = 0;
int failures = 0;

void expect(bool ok, const std::string &what) {
    std::printf("%s: %s\n", ok ? "ok" : "FAILED", what.c_str());
    ++(ok ? passes : failures);
}

std::string directory_of(const std::string &path) {
    auto slash = path.find_last_of('/');
    return slash == std::string::npos ? "." : path.substr(0, slash);
}

}  // namespace

int main(int argc, char **argv) {
    const std::string path = argc > 1 ? argv[1] : "scenarios/fig2.toml";
    std::ifstream file(path);
    std::stringstream text;
    text << file.rdbuf();

    IoracController *raw = nullptr;
    IoracStatus s = iorac_controller_create_from_toml(text.str().c_str(),
                                                      directory_of(path).c_str(), 0, &raw);
    expect(s == IORAC_STATUS_OK, std::string("create from TOML text: ") + iorac_status_name(s) +
                                     " " + iorac_last_error_message());
    Controller from_text(raw);
    raw = nullptr;
    s = iorac_controller_create_from_files(path.c_str(), nullptr, 0, &raw);
    expect(s == IORAC_STATUS_OK, "create from the scenario file");
    Controller from_file(raw);
    if (!from_text || !from_file) return 1;

    IoracDimensions dim{};
    iorac_controller_dimensions(from_text.get(), &dim);
    expect(dim.n_coordinates == 4 && dim.n_controlled == 4 && dim.n_motors == 4 &&
               dim.n_parameters == 7,
           "Arm4D dimensions 4, 4, 4, 7");

    std::vector<double> q{0.5, -1.0, -0.7, 1.0}, qdot{0.1, 0.2, -0.3, 0.4};
    std::vector<double> r{0.52, -1.05, -0.79, 1.05}, rdot(4, 0.0), rddot(4, 0.0);
    std::vector<double> u1(4), u2(4), xi(4), p_hat(7);
    s = iorac_controller_step(from_text.get(), 0.002, q.data(), qdot.data(), 4, r.data(),
                              rdot.data(), rddot.data(), 4, u1.data(), 4);
    expect(s == IORAC_STATUS_OK, "step");
    iorac_controller_step(from_file.get(), 0.002, q.data(), qdot.data(), 4, r.data(),
                          rdot.data(), rddot.data(), 4, u2.data(), 4);
    bool finite = true, same = true, nonzero = false;
    for (int i = 0; i < 4; ++i) {
        finite = finite && std::isfinite(u1[i]);
        same = same && u1[i] == u2[i];
        nonzero = nonzero || u1[i] != 0.0;
    }
    expect(finite && nonzero, "the torque is finite and not zero");
    expect(same, "text and file give the same torque");

    s = iorac_controller_output(from_text.get(), IORAC_QUANTITY_XI, xi.data(), xi.size());
    double xi0 = (q[0] - r[0]) * 4.0 + qdot[0];  // xi = eps_dot + K1 eps, K1 = 4 I
    expect(s == IORAC_STATUS_OK && std::fabs(xi[0] - xi0) < 1e-12, "xi = eps_dot + K1 eps");
    s = iorac_controller_output(from_text.get(), IORAC_QUANTITY_PARAMETER_ESTIMATE,
                                p_hat.data(), p_hat.size());
    expect(s == IORAC_STATUS_OK && p_hat[0] != 0.0, "p_hat adapted from zero");

    s = iorac_controller_step(from_text.get(), 0.004, q.data(), qdot.data(), 3, r.data(),
                              rdot.data(), rddot.data(), 4, u1.data(), 4);
    expect(s == IORAC_STATUS_INVALID_ARGUMENT &&
               std::string(iorac_last_error_message()) == "q has length 3, expected 4",
           std::string("wrong length: ") + iorac_last_error_message());
    s = iorac_controller_create_from_toml("name = \"x\"\n[timing]\nsim_rate_hz = -1.0\n", ".", 0,
                                          &raw);
    expect(s == IORAC_STATUS_LOAD && std::string(iorac_last_error_message()).size() > 0,
           std::string("invalid scenario: ") + iorac_last_error_message());

    std::printf("%d passed, %d failed\n", passes, failures);
    return failures == 0 ? 0 : 1;
}
