//! `fmc ft read` and `fmc ft calibrate-tool`: talk to an ATI sensor (serial F/T
//! controller or Net F/T) through the fmc-devices pipeline.

use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use fmc_ati::{BoxedSensor, OpenError, SensorAddress, SensorConfig, SensorSpec, open_sensor};
use fmc_devices::{
    ForceTorqueSensor, FtPipeline, Smoothing, WrenchSample, identify_tool, read_tool_observations,
    sensor_orientation_deg,
};
use fmc_math::nalgebra::Vector3;
use fmc_math::units::STANDARD_GRAVITY;

use crate::args::{Numbers, finite, number_list, write_json};
use crate::output::with_schema;

/// `fmc ft ...`
#[derive(Debug, Subcommand)]
pub enum FtCommand {
    /// Read samples (SI, sensor frame) from a sensor.
    Read(ReadArgs),
    /// Identify a tool's mass, centre of mass and the sensor offset from readings at three
    /// or more orientations.
    CalibrateTool(CalibrateArgs),
}

/// Which sensor, and how to reach it.
#[derive(Debug, Args)]
pub struct DeviceArgs {
    /// Serial F/T controller on this port (e.g. /dev/ttyUSB0 or a `fmc sim ati-serial` pty).
    #[arg(long, conflicts_with = "netft")]
    serial: Option<String>,
    /// Baud rate of the serial line (8N1).
    #[arg(long, default_value_t = 38_400)]
    baud: u32,
    /// Use binary records (`CD B`, with the `CD E` checksum) instead of ASCII.
    #[arg(long)]
    binary: bool,
    /// Net F/T at `HOST[:PORT]` (RDT port 49152 if not given).
    #[arg(long)]
    netft: Option<String>,
    /// HTTP port of the Net F/T for netftapi2.xml (0: do not ask, use --config).
    #[arg(long, default_value_t = 80)]
    http_port: u16,
    /// Sensor configuration (TOML: `[calibration]`, optional `[capacity]`); required for the
    /// serial controller, a fallback for the Net F/T.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Read timeout, milliseconds.
    #[arg(long, default_value_t = 500)]
    timeout_ms: u64,
}

/// Arguments of `fmc ft read`.
#[derive(Debug, Args)]
pub struct ReadArgs {
    #[command(flatten)]
    device: DeviceArgs,
    /// Samples to print.
    #[arg(long, default_value_t = 10)]
    count: usize,
    /// Bias first: average 100 readings and subtract them (thesis section 3.1.2.2).
    #[arg(long)]
    bias: bool,
    /// Moving average over N points (the thesis uses 16).
    #[arg(long, value_name = "N")]
    filter: Option<usize>,
    /// One JSON object per sample (`"schema": "fmc/ft-read/v1"`, `t_s`, `force_N`,
    /// `torque_Nm`).
    #[arg(long, conflicts_with = "csv")]
    json: bool,
    /// CSV with a header line: `t_s,sequence,fx_N,fy_N,fz_N,tx_Nm,ty_Nm,tz_Nm,status`
    /// (`t_s`: the sample's time on the reading clock, s since the sensor was opened).
    #[arg(long)]
    csv: bool,
}

/// Arguments of `fmc ft calibrate-tool`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Readings from a CSV file instead of a device: `rx,ry,rz,fx,fy,fz,tx,ty,tz` per
    /// line: the sensor's fixed X-Y-Z angles in the base (degrees) and the mean reading
    /// (N, N·m); `#` starts a comment.
    #[arg(long, conflicts_with_all = ["serial", "netft"])]
    observations: Option<PathBuf>,
    #[command(flatten)]
    device: DeviceArgs,
    /// Sensor orientation for each reading, `rx,ry,rz` degrees (fixed X-Y-Z angles of the
    /// sensor in the base); give it once per pose, three or more times.
    #[arg(long = "orientation", value_parser = number_list, allow_hyphen_values = true)]
    orientations: Vec<Numbers>,
    /// Readings averaged per pose.
    #[arg(long, default_value_t = 200)]
    samples: usize,
    /// The local gravitational acceleration, m/s² (the mass is the weight read over it;
    /// default: standard gravity, 9.80665 — a robot model's own `gravity` may differ).
    #[arg(long, default_value_t = STANDARD_GRAVITY, value_name = "G")]
    gravity_m_per_s2: f64,
    /// Do not wait for Enter before each pose.
    #[arg(long)]
    no_wait: bool,
    /// Print JSON (`"schema": "fmc/ft-calibrate-tool/v1"`, or `fmc/ident-payload/v1` as
    /// `fmc ident payload`).
    #[arg(long)]
    json: bool,
    /// The schema name of the JSON output (set by `fmc ident payload`).
    #[arg(skip = "ft-calibrate-tool")]
    pub schema: &'static str,
}

fn open(d: &DeviceArgs) -> Result<(BoxedSensor, Option<SensorConfig>)> {
    // Through the bounded reader (64 KiB); the error names the file.
    let config = d.config.as_deref().map(SensorConfig::load).transpose()?;
    let address = match (&d.serial, &d.netft) {
        (Some(port), _) => SensorAddress::Serial {
            port: port.clone(),
            baud: d.baud,
            binary: d.binary,
        },
        (None, Some(host)) => SensorAddress::NetFt {
            host: host.clone(),
            http_port: (d.http_port != 0).then_some(d.http_port),
        },
        (None, None) => crate::usage!("give --serial PATH or --netft HOST[:PORT]"),
    };
    let timeout = Duration::from_millis(d.timeout_ms);
    match open_sensor(&SensorSpec {
        address,
        config,
        timeout,
    }) {
        Ok(sensor) => Ok((sensor, config)),
        Err(OpenError::SerialNeedsCalibration) => crate::usage!(
            "--serial needs --config with the transducer's counts per unit ([calibration])"
        ),
        Err(OpenError::NetFtNeedsCalibration) => crate::usage!(
            "--http-port 0 (do not ask the Net F/T for its calibration) needs --config with \
             the sensor's [calibration]; or give the HTTP port (default 80) to read it from \
             the device"
        ),
        Err(e) => Err(e.into()),
    }
}

/// Runs an `fmc ft` command.
pub fn run(cmd: FtCommand, out: &mut dyn Write) -> Result<()> {
    match cmd {
        FtCommand::Read(a) => read(a, out),
        FtCommand::CalibrateTool(a) => calibrate(a, out),
    }
}

fn read(a: ReadArgs, out: &mut dyn Write) -> Result<()> {
    let (sensor, config) = open(&a.device)?;
    let mut p = FtPipeline::new(sensor);
    if let Some(cap) = config.and_then(|c| c.capacity) {
        p.processor_mut().set_capacity(Some(cap.to_capacity()?));
    }
    if let Some(n) = a.filter {
        p.processor_mut()
            .set_smoothing(Smoothing::MovingAverage { points: n })?;
    }
    if a.bias {
        p.auto_bias(100).context("bias")?;
    }
    if a.csv {
        writeln!(out, "{}", WrenchSample::CSV_HEADER)?;
    }
    for _ in 0..a.count {
        let s = p.read().context("reading")?;
        let what = format!("the wrench of sample {}", s.sequence);
        finite(&what, s.wrench.to_vector().iter())?;
        if a.json {
            write_json(out, &with_schema("ft-read", serde_json::to_value(s)?))?;
        } else if a.csv {
            writeln!(out, "{}", s.csv_row())?;
        } else {
            writeln!(out, "{s}")?;
        }
    }
    Ok(())
}

fn orientation(deg: &[f64]) -> Result<fmc_math::nalgebra::Rotation3<f64>> {
    match deg {
        &[rx, ry, rz] => Ok(sensor_orientation_deg([rx, ry, rz])),
        _ => crate::usage!("an orientation is rx,ry,rz (3 values), got {}", deg.len()),
    }
}

fn calibrate(a: CalibrateArgs, out: &mut dyn Write) -> Result<()> {
    let obs = if let Some(path) = &a.observations {
        read_tool_observations(path)?
    } else {
        if a.orientations.len() < 3 {
            crate::usage!("give --orientation at least three times (one per pose)");
        }
        let (sensor, _) = open(&a.device)?;
        let mut p = FtPipeline::new(sensor);
        let mut obs = Vec::new();
        let stdin = std::io::stdin();
        for (k, o) in a.orientations.iter().enumerate() {
            p.processor_mut().set_tool_orientation(orientation(&o.0)?)?;
            if !a.no_wait {
                crate::note!(
                    "pose {}: hold the tool still at rx,ry,rz = {:?} deg, then press Enter",
                    k + 1,
                    o.0
                );
                let mut line = String::new();
                stdin.lock().read_line(&mut line)?;
            }
            obs.push(
                p.observe_tool(a.samples)
                    .with_context(|| format!("pose {}", k + 1))?,
            );
        }
        obs
    };
    if !(a.gravity_m_per_s2.is_finite() && a.gravity_m_per_s2 > 0.0) {
        crate::usage!("--gravity-m-per-s2 must be a finite number > 0");
    }
    let g = Vector3::new(0.0, 0.0, -a.gravity_m_per_s2);
    let id = identify_tool(&obs, &g)?;
    let (c, f0, t0) = (id.load.com, id.offset.force, id.offset.torque);
    finite("the tool mass", &[id.load.mass])?;
    finite("the tool centre of mass", c.iter())?;
    finite("the sensor offset", f0.iter().chain(t0.iter()))?;
    finite("the residual", id.residual_rms.to_vector().iter())?;
    if a.json {
        write_json(out, &with_schema(a.schema, serde_json::to_value(id)?))?;
    } else {
        write!(out, "{id}")?;
    }
    Ok(())
}
