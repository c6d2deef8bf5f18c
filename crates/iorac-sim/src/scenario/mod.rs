//! Scenario files: one TOML format for every closed-loop experiment, an open tree or a
//! closed chain, read in two stages: [`mod@file`] parses the text into serde types (unknown
//! keys are errors), [`compile()`] validates it and builds the immutable
//! [`RunDescription`] the runner executes. Every error names the file, the line and the key.
//! Paths are relative to the scenario file's directory.
//!
//! # Schema
//!
//! ```toml
//! name = "fig2"                       # output directory and report heading
//! description = "..."                 # optional
//! seed = 1                            # optional (default 1): base seed of seeded signals
//!
//! [models]
//! plant = "../models/arm4d/plant.toml"                 # the true system (.toml or .urdf)
//! controller = "../models/arm4d/controller_body2.toml" # the controller's model, same joints
//!
//! [timing]
//! sim_rate_hz = 500.0                 # RK4 step h = 1 / sim_rate_hz
//! control_rate_hz = 250.0             # must divide sim_rate_hz
//! duration_s = 300.0                  # samples t = 0, h, ..., duration_s
//!
//! [initial]                           # optional; default rest at zero
//! q = [0.52, -1.05, -0.79, 1.05]      # controlled coordinates: a tree's joints, a closed
//! qdot = [0.0, 0.0, 0.0, 0.0]         #   chain's independent coordinates
//! solve_closure = true                # closed chains: solve the dependent coordinates
//!
//! [plant]                             # optional, closed chains only
//! stabilisation = { velocity_gain = 100.0, position_gain = 100.0 }   # the default
//! velocity_product = "exact"          # | "authors" (departure TAWE-D1)
//!
//! [actuation]                         # optional; default one motor per joint (J_u = I)
//! joints = ["w1", "w2"]               # a motor on each of these joints, or
//! # input_jacobian = 1.0              #   a constant J_u (number, diagonal or rows)
//!
//! [[user_torques]]                    # optional: torques of the wearer
//! name = "rud"
//! body_frame = "ArmIMU2AdjustFrame"   # a frame of the body it acts on
//! axis_frame = "ArmBaseDevFrame"      # the frame of the axis
//! axis = [0.0, 0.0, 1.0]
//!
//! [[blocks]]                          # uncertain parameters, p = blocks in this order
//! kind = "paper_body"                 # | "paper_body_full" | "rigid_body" | "joint_damping" | "bmflc"
//! name = "body2"
//! body = "forearm"                    # body blocks: the controller-model body
//! vertices = ["v1", "v2", "v3", "v4"] # paper bodies: load-tetrahedron vertex frames
//! # joints = ["q1", "q2"]             # damping and BMFLC blocks
//! # frequencies = { kind = "linspace", lo_hz = 2.0, hi_hz = 7.0, n = 16 }   # BMFLC
//! # time_in_regressor = true          # BMFLC; false = departure EST-D1
//! p_true = [4.5, 0.87, 0.18, 1.03, -0.24, 1.66, 0.65]   # optional (parameter errors)
//! p_hat0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]          # optional, default zeros
//! adapt = true                        # or one flag per parameter
//! # gamma_inv = 2.0                   # this block's part of Gamma^-1 (number or diagonal)
//!
//! [controller]
//! factorisation = "christoffel"       # | "body_jacobian" | "reference" (departure ARM-D3)
//! # fd_step = 0.002                   # "reference" only; default the plant step
//! k1 = 4.0                            # matrices: number (x I), list (diagonal), rows
//! k2 = 0.25
//! k3 = 2.0
//! c1 = 4.0
//! c2 = 2.0                            # optional, default 2
//! jw = 1.0                            # J_w, or { input_jacobian_times = 0.5 } (s J_u(q(0)))
//! gamma_inv = [2.0, 0.2, 0.2, 0.2, 2.0, 2.0, 2.0]   # over all of p, unless per block
//! # damping_velocity = "controller"   # closed chains: | "measured" (departure EST-D4)
//!
//! [[feedback]]                        # one closed-loop run each; default one "iorac"
//! name = "smc"
//! kind = "smc"                        # | "pd" | "iorac"
//! switching_gain = [1.0, 0.5, 1.0, 0.5]
//! sharpness = 100.0
//!
//! [reference]                         # r(t) of the controlled coordinates
//! frequencies = { kind = "linspace", lo_hz = 0.2, hi_hz = 0.4, n = 10 }  # or { kind = "list", hz = [...] }
//! amplitudes = { kind = "seeded", base = 0.4 }   # seed = scenario seed + seed_offset
//! # amplitudes = { kind = "explicit", sine = [[...], ...], cosine = [[...], ...] }
//! seed_offset = 0
//! scale = [1.0, 1.0, 0.5, 1.0]
//! offset = [0.52, -1.05, -0.79, 1.05]
//!
//! [disturbance]                       # optional: added to each motor command
//! [user_torque]                       # optional: the wearer's torques (rows = [[user_torques]])
//!
//! [estimator]                         # optional: wrist identification (docs/estimators.md)
//! kind = "wrist_identification"
//! forearm_imu = "ArmIMU1Frame"        # plant frames of the IMUs and of the wrist base
//! hand_imu = "ArmIMU2Frame"
//! wrist_base = "ArmBaseDevFrame"
//! coordinates = { rud = "rud", fe = "fe", sp = "sp" }
//! coupling_gain = "estimate"          # | "filter_step" (departure EST-D3)
//! noise_sampling = "running"          # | "frozen" (departure EST-D2)
//! [estimator.controller_model]        # where the identified geometry goes
//! base_body = "wrist_rud"
//! base_frames = ["ArmBaseDevFrame"]
//! hand_body = "hand"
//! hand_frames = ["ArmIMU2Frame"]
//! coupling_constraint = "wrist_coupling"
//! [[estimator.noise]]                 # measurement noise: displacement (3), orientation (3)
//!
//! [warmup]                            # optional: the estimator alone, before the run
//! duration_s = 30.0
//! driver = "computed_torque_user"
//! noise_time_offset_s = 120.0
//!
//! [output]
//! csv_stride = 1                      # write every k-th sample to timeseries.csv
//! regressor_every_s = 0.0             # J_p snapshots (identifiability analyses)
//!
//! [metrics]                           # generic figures of merit
//! windows = [[0.0, 60.0], [60.0, 300.0]]
//! sample_times_s = [10.0, 300.0]
//! chatter_cutoff_hz = 20.0
//!
//! [analysis]                          # optional: a case-study analysis (its own keys)
//! kind = "arm4d_fig2"
//! ```

pub mod compile;
pub mod description;
pub mod error;
pub mod file;
pub mod location;
pub mod matrix;
pub mod safety;

use std::path::Path;

pub use compile::compile;
pub use description::RunDescription;
pub use error::ScenarioError;
pub use file::ScenarioFile;
pub use matrix::MatrixSpec;

/// Parses a scenario's TOML text (`name` is the file name shown in errors).
#[allow(clippy::result_large_err)]
pub fn parse(text: &str, name: &str) -> Result<ScenarioFile, ScenarioError> {
    toml::from_str(text).map_err(|e| {
        let location = match e.span() {
            Some(span) => {
                let start = span.start.min(text.len());
                format!("{name}, line {}", text[..start].matches('\n').count() + 1)
            }
            None => name.to_string(),
        };
        ScenarioError::Parse {
            location,
            message: e.message().split_whitespace().collect::<Vec<_>>().join(" "),
        }
    })
}

/// Reads, parses and compiles the scenario at `path`; `seed` (if given) replaces its seed.
#[allow(clippy::result_large_err)]
pub fn load(path: &Path, seed: Option<u64>) -> Result<RunDescription, ScenarioError> {
    let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let name = path.display().to_string();
    let file = parse(&text, &name)?;
    compile(file, path, &text, seed)
}
