//! The replay's JSON document: the scene of the plant, the frames and what changes from one
//! to the next (joint coordinates of each feedback variant, the reference, the belief of each
//! uncertain block), the plot tracks of every controlled coordinate, and the time-line marks.
//! The page (`assets/replay.js`) reads nothing else; the format is versioned by `format`.
//!
//! Per frame `k` (rows of [`crate::frames::Frames`]): `time[k]`; per variant, `q` holds the
//! `n_q` coordinates of frame `k` at `k n_q ..`; per variant, the tracking error
//! `epsilon = q - r` (rad or m) of each controlled coordinate (`errors`) and the command `u`
//! and its feedback part `u_b` (N m or N) of each motor (`torques`; `joint_motor` names the
//! motor of each controlled joint), each as the value at the frame and the smallest and
//! largest value up to the next frame; per variant and block, the
//! [`crate::belief::BELIEF_ROW`] numbers of its belief at the frame (estimate `p_hat` used
//! at that sample).

use iorac_sim::scenario::RunDescription;
use serde::Serialize;
use serde_json::{json, Value};

use crate::belief::{block_bodies, Belief, BlockBody, BELIEF_ROW, BELIEF_ROW_NAMES};
use crate::buffer::{encoded_bytes, Buffer};
use crate::error::{Result, ViewError};
use crate::frames::{stride_for, Frames};
use crate::markers::{failure_marker, sort_markers, supervisor_markers, Marker};
use crate::scene::{scene_of, Placement, Scene};
use crate::time_series::TimeSeries;
use crate::visuals::{read_visuals, urdf_of_model_source};

/// Version of the document format.
pub const FORMAT: u32 = 1;

/// How a replay is sampled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplayOptions {
    /// Frames per second of simulated time wanted (default 25).
    pub frame_rate_hz: f64,
    /// Largest replay file (bytes, default 19 000 000): the frame rate is halved until the
    /// estimated file fits.
    pub max_bytes: usize,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        Self {
            frame_rate_hz: 25.0,
            max_bytes: 19_000_000,
        }
    }
}

/// A run of a variant that ended early.
#[derive(Clone, Debug, PartialEq)]
pub struct EndedEarly {
    /// The variant.
    pub variant: String,
    /// Time of the failure (s), if known.
    pub t_s: Option<f64>,
    /// What failed.
    pub message: String,
}

#[derive(Serialize)]
struct Track {
    value: Buffer,
    min: Buffer,
    max: Buffer,
}

fn track(frames: &Frames, column: &[f64]) -> Track {
    let (lo, hi) = frames.envelope(column);
    Track {
        value: Buffer::f32(&frames.sample(column)),
        min: Buffer::f32(&lo),
        max: Buffer::f32(&hi),
    }
}

fn belief_json(b: &Belief) -> Vec<Option<f64>> {
    b.to_row()
        .iter()
        .map(|x| x.is_finite().then_some(*x))
        .collect()
}

/// The scene of the plant of `d` (its URDF visuals read when it has a URDF).
pub fn plant_scene(d: &RunDescription, blocks: &[BlockBody]) -> Result<Scene> {
    let model = &d.plant.model;
    let visuals = match urdf_of_model_source(&d.plant.source)? {
        Some(urdf) => Some(read_visuals(&urdf)?),
        None => None,
    };
    let vertex_frames: Vec<String> = blocks
        .iter()
        .filter_map(|b| b.vertex_frames.clone())
        .flatten()
        .collect();
    let q0 = &d.plant.initial_state[..model.nq()];
    scene_of(
        model,
        q0,
        visuals.as_ref(),
        &vertex_frames,
        d.plant.closure.as_ref().map(|c| &c.constraints),
    )
}

/// The document of the replay of `series` (the time series of the runs of `d`), with the
/// runs that ended early and further marks (e.g. of an `events.json`).
pub fn replay_document(
    d: &RunDescription,
    series: &TimeSeries,
    ended_early: &[EndedEarly],
    events: &[Marker],
    options: &ReplayOptions,
) -> Result<Value> {
    let model = &d.plant.model;
    let nq = model.nq();
    let coordinates = model.coordinate_names();
    let controlled = &d.controller.controlled;
    let controlled_names = d.controlled_names();
    let motors = &d.plant.motor_names;
    let variants: Vec<String> = d
        .controller
        .variants
        .iter()
        .map(|v| v.name.clone())
        .collect();
    let times = series.times()?;
    if times.is_empty() {
        return Err(ViewError::data("time series", "has no sample to replay"));
    }
    if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[1] <= w[0]) {
        return Err(ViewError::data(
            "time series column 't'",
            "times must be finite and increasing",
        ));
    }
    let mut notes = Vec::new();
    let blocks = block_bodies(model, &d.controller.model, &d.controller.blocks, &mut notes)?;
    let scene = plant_scene(d, &blocks)?;
    notes.extend(scene.notes.iter().cloned());

    // The frame rate that fits the budget.
    let reference_whole = {
        let mut c = controlled.clone();
        c.sort_unstable();
        c == (0..nq).collect::<Vec<_>>()
    };
    let per_frame = encoded_bytes(1, 8)
        + variants.len()
            * (encoded_bytes(nq, 8)
                + encoded_bytes((controlled.len() + 2 * motors.len()) * 3, 4)
                + encoded_bytes(blocks.len() * BELIEF_ROW, 4))
        + if reference_whole {
            encoded_bytes(nq, 4)
        } else {
            0
        };
    let fixed = crate::html::page_bytes()
        + scene
            .meshes
            .iter()
            .map(|m| encoded_bytes(m.positions.len() + m.indices.len(), 4))
            .sum::<usize>()
        + 200_000;
    if fixed > options.max_bytes {
        return Err(ViewError::data(
            "replay",
            format!(
                "the meshes alone take about {} MB, more than the {} MB a replay may have; \
                 simplify the meshes",
                fixed / 1_000_000,
                options.max_bytes / 1_000_000
            ),
        ));
    }
    let mut stride = stride_for(times, options.frame_rate_hz);
    let mut frames = Frames::every(times.len(), stride);
    while fixed + frames.len() * per_frame > options.max_bytes && frames.len() > 2 {
        stride *= 2;
        frames = Frames::every(times.len(), stride);
    }

    // The motor of each controlled joint: the motor of its name, else the motor of its index
    // when there are as many motors as controlled joints.
    let joint_motor: Vec<Option<usize>> = controlled_names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            motors
                .iter()
                .position(|m| m == name)
                .or_else(|| (motors.len() == controlled.len()).then_some(k))
        })
        .collect();
    let mut variant_docs = Vec::new();
    let mut markers = supervisor_markers(series, &variants)?;
    for v in &variants {
        let q = frames
            .interleave(&series.require_all(coordinates.iter().map(|c| format!("{v}.q.{c}")))?);
        let errors: Vec<Track> = controlled_names
            .iter()
            .map(|name| {
                let qc = series.require(&format!("{v}.q.{name}"))?;
                let rc = series.require(&format!("r.{name}"))?;
                let error: Vec<f64> = qc.iter().zip(rc).map(|(q, r)| q - r).collect();
                Ok(track(&frames, &error))
            })
            .collect::<Result<_>>()?;
        let torques: Vec<Value> = motors
            .iter()
            .map(|m| {
                let u = series.require(&format!("{v}.u.{m}"))?;
                let ub = series.require(&format!("{v}.u_b.{m}"))?;
                Ok(json!({"motor": m, "u": track(&frames, u), "u_b": track(&frames, ub)}))
            })
            .collect::<Result<_>>()?;
        let mut beliefs = Vec::new();
        for b in &blocks {
            let names = &d.controller.parameter_names[b.offset..b.offset + b.len];
            let p_hat = frames
                .interleave(&series.require_all(names.iter().map(|n| format!("{v}.p_hat.{n}")))?);
            let rows: Vec<f64> = p_hat
                .chunks(b.len)
                .flat_map(|p| b.belief(p).to_row())
                .collect();
            beliefs.push(Buffer::f32(&rows));
        }
        let failure = ended_early.iter().find(|e| &e.variant == v);
        if let Some(f) = failure {
            markers.push(failure_marker(v, f.t_s, times[times.len() - 1], &f.message));
        }
        variant_docs.push(json!({
            "name": v,
            "q": Buffer::f64(&q),
            "errors": errors,
            "torques": torques,
            "beliefs": beliefs,
            "ended_early": failure.map(|f| json!({"t_s": f.t_s, "message": f.message})),
        }));
    }
    markers.extend(events.iter().cloned());
    sort_markers(&mut markers);

    let reference = if reference_whole {
        let r =
            frames.interleave(&series.require_all(coordinates.iter().map(|c| format!("r.{c}")))?);
        Some(Buffer::f32(&r))
    } else {
        None
    };

    let blocks_doc: Vec<Value> = blocks
        .iter()
        .map(|b| {
            let p_true = &d.controller.p_true[b.offset..b.offset + b.len];
            let truth = p_true
                .iter()
                .all(|x| x.is_finite())
                .then(|| belief_json(&b.belief(p_true)));
            json!({
                "name": b.name,
                "kind": b.kind,
                "body": b.plant_body,
                "placement": Placement::from(&b.in_plant_body),
                "vertices": b.vertices.map(|x| x.map(<[f64; 3]>::from)),
                "vertex_frames": b.vertex_frames,
                "parameters": d.controller.parameter_names[b.offset..b.offset + b.len],
                "truth": truth,
            })
        })
        .collect();

    let time: Vec<f64> = frames.sample(times);
    let sample_period = if times.len() > 1 {
        (times[times.len() - 1] - times[0]) / (times.len() - 1) as f64
    } else {
        0.0
    };
    Ok(json!({
        "format": FORMAT,
        "scenario": {
            "name": d.name(),
            "description": d.file.description,
            "file": d.path.display().to_string(),
            "seed": d.seed,
            "duration_s": d.timing.duration_s,
        },
        "coordinates": coordinates,
        "controlled": controlled,
        "motors": motors,
        "joint_motor": joint_motor,
        "scene": {
            "up": scene.up,
            "scale": scene.scale,
            "bodies": scene.bodies,
            "frames": scene.frames,
            "shapes": scene.shapes,
            "meshes": scene.meshes.iter().map(|m| json!({
                "filename": m.filename,
                "positions": Buffer::f32_exact(&m.positions),
                "indices": Buffer::u32(&m.indices),
            })).collect::<Vec<_>>(),
            "centres_of_mass": scene.centres_of_mass,
            "point_weights": scene.point_weights,
            "closures": scene.closures,
        },
        "time": {
            "frames": frames.len(),
            "stride": frames.stride,
            "sample_period_s": sample_period,
            "t": Buffer::f64(&time),
        },
        "variants": variant_docs,
        "reference": reference,
        "blocks": blocks_doc,
        "belief_row": BELIEF_ROW_NAMES,
        "markers": markers,
        "notes": notes,
    }))
}
