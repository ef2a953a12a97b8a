//! The channels of a recording: topic, schema name, JSON Schema, and how a
//! [`CycleSample`] becomes each topic's JSON message. `docs/recording.md` is this table in
//! prose.

use serde_json::{Value, json};

use crate::sample::CycleSample;

/// One channel: topic, schema name, JSON Schema (draft 2020-12) of its messages, what it is.
/// The recording and the live view (`fmc-live`) both serve these channels, messages
/// encoded `json`, schemas encoded `jsonschema`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Topic {
    /// The topic, e.g. `/fmc/wrench`.
    pub topic: &'static str,
    /// The schema's name, e.g. `fmc.Wrench` (`foxglove.PoseInFrame` for the pose).
    pub schema_name: &'static str,
    /// The JSON Schema of the topic's messages, as text.
    pub schema: &'static str,
    /// What the topic carries (`docs/recording.md`).
    pub what: &'static str,
}

const WRENCH: &str = r#"{"type":"object","title":"fmc.Wrench","properties":{"t_s":{"type":"number","description":"time from the start of the run, s"},"cycle":{"type":"integer"},"frame":{"type":"string","description":"base_aligned (eq. 4-1) or sensor"},"fx_N":{"type":["number","null"]},"fy_N":{"type":["number","null"]},"fz_N":{"type":["number","null"]},"tx_Nm":{"type":["number","null"]},"ty_Nm":{"type":["number","null"]},"tz_Nm":{"type":["number","null"]}}}"#;
const POSE: &str = r#"{"type":"object","title":"foxglove.PoseInFrame","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"frame_id":{"type":"string"},"pose":{"type":"object","properties":{"position":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},"orientation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}}}}"#;
const TWIST: &str = r#"{"type":"object","title":"fmc.Twist","properties":{"t_s":{"type":"number"},"vx_m_per_s":{"type":["number","null"]},"vy_m_per_s":{"type":["number","null"]},"vz_m_per_s":{"type":["number","null"]},"wx_rad_per_s":{"type":["number","null"]},"wy_rad_per_s":{"type":["number","null"]},"wz_rad_per_s":{"type":["number","null"]}}}"#;
const JOINTS: &str = r#"{"type":"object","title":"fmc.Joints","properties":{"t_s":{"type":"number"},"commanded_rad":{"type":"array","items":{"type":["number","null"]}},"measured_rad":{"type":"array","items":{"type":["number","null"]}}}}"#;
const CONTROL: &str = r#"{"type":"object","title":"fmc.Control","properties":{"t_s":{"type":"number"},"cycle":{"type":"integer"},"phase":{"type":"integer"},"phase_name":{"type":"string"},"reference_N":{"type":["number","null"]},"normal_force_N":{"type":["number","null"]},"dux_m":{"type":["number","null"]},"duy_m":{"type":["number","null"]},"duz_m":{"type":["number","null"]},"dwx_rad":{"type":["number","null"]},"dwy_rad":{"type":["number","null"]},"dwz_rad":{"type":["number","null"]},"held":{"type":"boolean","description":"no fresh sensor sample: no motion commanded"},"supervisor":{"type":"string","description":"running or stopped"},"stop_reason":{"type":["string","null"]}}}"#;
const TRUTH: &str = r#"{"type":"object","title":"fmc.Truth","properties":{"t_s":{"type":"number"},"x_m":{"type":"number"},"y_m":{"type":"number"},"z_m":{"type":"number"}}}"#;
const LOOP: &str = r#"{"type":"object","title":"fmc.Loop","properties":{"t_s":{"type":"number"},"cycle":{"type":"integer"},"busy_s":{"type":["number","null"]},"dropped":{"type":"integer","description":"samples the recorder dropped so far (its queue was full)"}}}"#;
const RUN_END_SCHEMA: &str = r#"{"type":"object","title":"fmc.RunEnd","properties":{"cycles":{"type":"integer"},"dropped":{"type":"integer"},"stopped":{"type":["string","null"],"description":"the supervisor's stop code, null when the run completed"}}}"#;

/// Every channel, in a fixed order: [`messages`] names a channel by its index here, and
/// the last one ([`RUN_END_CHANNEL`]) carries the end-of-run message ([`run_end`]).
pub const CHANNELS: [Topic; 9] = [
    Topic {
        topic: "/fmc/wrench",
        schema_name: "fmc.Wrench",
        schema: WRENCH,
        what: "the processed wrench the law saw, base-aligned (eq. 4-1), N and N·m",
    },
    Topic {
        topic: "/fmc/wrench_sensor",
        schema_name: "fmc.Wrench",
        schema: WRENCH,
        what: "the newest fresh sample as the sensor sent it: sensor frame, before bias, filters and transform",
    },
    Topic {
        topic: "/fmc/pose",
        schema_name: "foxglove.PoseInFrame",
        schema: POSE,
        what: "the commanded tool pose in the base frame (Foxglove's pose schema: the 3D panel draws it)",
    },
    Topic {
        topic: "/fmc/twist",
        schema_name: "fmc.Twist",
        schema: TWIST,
        what: "the commanded tool twist Δu/T, m/s and rad/s",
    },
    Topic {
        topic: "/fmc/joints",
        schema_name: "fmc.Joints",
        schema: JOINTS,
        what: "the joint command of the cycle and the joints measured, rad (m for prismatic joints)",
    },
    Topic {
        topic: "/fmc/control",
        schema_name: "fmc.Control",
        schema: CONTROL,
        what: "phase, force reference and normal force (N), Δu (m, rad), sensor hold, supervisor state and stop reason",
    },
    Topic {
        topic: "/fmc/truth",
        schema_name: "fmc.Truth",
        schema: TRUTH,
        what: "the true tool position of a simulated world, m (simulated cells only)",
    },
    Topic {
        topic: "/fmc/loop",
        schema_name: "fmc.Loop",
        schema: LOOP,
        what: "loop timing: the cycle's busy time on the cell's clock (s), samples dropped by the recorder",
    },
    Topic {
        topic: "/fmc/run",
        schema_name: "fmc.RunEnd",
        schema: RUN_END_SCHEMA,
        what: "one message at the end: cycles, samples dropped, the stop code (null: completed)",
    },
];

/// The recording's topics with what each carries (`docs/recording.md`).
pub const TOPICS: [(&str, &str); 9] = [
    (ALL[0].topic, ALL[0].what),
    (ALL[1].topic, ALL[1].what),
    (ALL[2].topic, ALL[2].what),
    (ALL[3].topic, ALL[3].what),
    (ALL[4].topic, ALL[4].what),
    (ALL[5].topic, ALL[5].what),
    (ALL[6].topic, ALL[6].what),
    (ALL[7].topic, ALL[7].what),
    (ALL[8].topic, ALL[8].what),
];

/// A finite number, or JSON null.
fn n(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

fn wrench(s: &CycleSample, w: &[f64; 6], frame: &str) -> Value {
    json!({
        "t_s": s.t_s, "cycle": s.cycle, "frame": frame,
        "fx_N": n(w[0]), "fy_N": n(w[1]), "fz_N": n(w[2]),
        "tx_Nm": n(w[3]), "ty_Nm": n(w[4]), "tz_Nm": n(w[5]),
    })
}

/// The index in [`CHANNELS`] of `/fmc/run`, the one message at the end of a run.
pub const RUN_END_CHANNEL: usize = CHANNELS.len() - 1;

/// The channels under the name the writer and the reader use.
pub(crate) use self::CHANNELS as ALL;

/// The end-of-run message of `/fmc/run`: `cycles` run, samples `dropped`, and the
/// supervisor's stop code (`None`, JSON `null`: the run completed).
pub fn run_end(cycles: u64, dropped: u64, stopped: Option<&str>) -> Value {
    json!({"cycles": cycles, "dropped": dropped, "stopped": stopped})
}

/// The messages of one sample, `(index into [`CHANNELS`], JSON)`, with `dropped` the samples
/// dropped so far (written to `/fmc/loop`); topics a sample has no data for (no raw
/// wrench, no truth) are left out. `phases` are the task's phase names, indexed by
/// [`CycleSample::phase`]. Allocates: call it off the control loop's thread.
pub fn messages(s: &CycleSample, phases: &[String], dropped: u64) -> Vec<(usize, Value)> {
    let mut out = Vec::with_capacity(8);
    out.push((0, wrench(s, &s.wrench, "base_aligned")));
    if s.wrench_sensor.iter().any(|x| x.is_finite()) {
        out.push((1, wrench(s, &s.wrench_sensor, "sensor")));
    }
    let sec = s.t_s.max(0.0).floor();
    out.push((
        2,
        json!({
            "timestamp": {"sec": sec as u64, "nsec": ((s.t_s.max(0.0) - sec) * 1e9).round().min(999_999_999.0) as u64},
            "frame_id": "base",
            "pose": {
                "position": {"x": n(s.position_m[0]), "y": n(s.position_m[1]), "z": n(s.position_m[2])},
                "orientation": {"x": s.orientation[0], "y": s.orientation[1], "z": s.orientation[2], "w": s.orientation[3]},
            },
        }),
    ));
    out.push((
        3,
        json!({
            "t_s": s.t_s,
            "vx_m_per_s": n(s.twist[0]), "vy_m_per_s": n(s.twist[1]), "vz_m_per_s": n(s.twist[2]),
            "wx_rad_per_s": n(s.twist[3]), "wy_rad_per_s": n(s.twist[4]), "wz_rad_per_s": n(s.twist[5]),
        }),
    ));
    let k = s.dof as usize;
    out.push((
        4,
        json!({
            "t_s": s.t_s,
            "commanded_rad": s.q_commanded[..k].iter().map(|x| n(*x)).collect::<Vec<_>>(),
            "measured_rad": s.q_measured[..k].iter().map(|x| n(*x)).collect::<Vec<_>>(),
        }),
    ));
    let phase_name = phases.get(s.phase as usize).map_or("done", |p| p.as_str());
    out.push((
        5,
        json!({
            "t_s": s.t_s, "cycle": s.cycle, "phase": s.phase, "phase_name": phase_name,
            "reference_N": n(s.reference_n), "normal_force_N": n(s.normal_force_n),
            "dux_m": n(s.du[0]), "duy_m": n(s.du[1]), "duz_m": n(s.du[2]),
            "dwx_rad": n(s.du[3]), "dwy_rad": n(s.du[4]), "dwz_rad": n(s.du[5]),
            "held": s.held,
            "supervisor": if s.stopped.is_some() { "stopped" } else { "running" },
            "stop_reason": s.stopped,
        }),
    ));
    if s.true_position_m.iter().all(|x| x.is_finite()) {
        out.push((
            6,
            json!({"t_s": s.t_s, "x_m": s.true_position_m[0], "y_m": s.true_position_m[1], "z_m": s.true_position_m[2]}),
        ));
    }
    out.push((
        7,
        json!({"t_s": s.t_s, "cycle": s.cycle, "busy_s": n(s.busy_s), "dropped": dropped}),
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_is_json_and_every_message_key_is_in_its_schema() {
        let mut s = CycleSample::new(3, 1.25);
        s.wrench = [1.0, 2.0, 3.0, 0.1, 0.2, 0.3];
        s.wrench_sensor = [1.0; 6];
        s.true_position_m = [0.1, 0.2, 0.3];
        s.set_joints(&[0.1, 0.2], &[0.1, 0.25]);
        let phases = vec!["approach".to_string()];
        let msgs = messages(&s, &phases, 0);
        assert_eq!(msgs.len(), 8);
        for (i, m) in msgs {
            let schema: Value = serde_json::from_str(ALL[i].schema).unwrap();
            let props = schema["properties"].as_object().unwrap();
            for k in m.as_object().unwrap().keys() {
                assert!(
                    props.contains_key(k),
                    "{}: `{k}` not in its schema",
                    ALL[i].topic
                );
            }
        }
        let end: Value = serde_json::from_str(ALL[RUN_END_CHANNEL].schema).unwrap();
        assert!(end["properties"]["stopped"].is_object());
        let msg = run_end(3, 1, Some("force-limit"));
        for k in msg.as_object().unwrap().keys() {
            assert!(
                end["properties"].get(k).is_some(),
                "/fmc/run: `{k}` not in its schema"
            );
        }
        // NaN is null, never a string or a number.
        let m = messages(&CycleSample::new(0, 0.0), &phases, 0);
        assert_eq!(m[0].1["fx_N"], Value::Null);
        let joints = m.iter().find(|(i, _)| *i == 4).unwrap();
        assert_eq!(joints.1["commanded_rad"], json!([]));
        assert!(
            m.iter().all(|(i, _)| *i != 1 && *i != 6),
            "no raw wrench, no truth"
        );
    }
}
