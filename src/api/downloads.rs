//! CSV and SVG renderings of finished jobs.

use super::error::ApiError;
use super::model_dto::TouchdownDto;
use super::types::*;
use crate::jobs::{JobKind, JobRecord, JobStatus};
use crate::plot::{category_map, heat_map, Category, Chart, Series};
use serde_json::Value;
use std::fmt::Write;

/// Units of the swept and summary quantities.
pub fn unit(name: &str) -> &'static str {
    match name {
        "body_mass" | "load_mass" => "kg",
        "leg_stiffness" | "suspension_stiffness" => "N/m",
        "leg_damping" | "suspension_damping" => "N·s/m",
        "leg_length" | "stride_length" | "body_amplitude" | "load_amplitude" | "load_height" => "m",
        "touchdown_angle_deg" | "initial.angle_deg" | "angle_deg" => "deg",
        "gravity" => "m/s²",
        "hip_torque.torque" | "hip_torque_max" | "hip_torque_rms" => "N·m",
        "hip_torque.gain" => "N·s",
        "hip_torque.target_speed" | "initial.speed" | "avg_speed" | "speed" | "load_velocity" => {
            "m/s"
        }
        "stride_frequency_hz" => "Hz",
        "stride_frequency_rad_s" => "rad/s",
        "stance_duration" => "s",
        "peak_load_force" | "min_load_force" => "N",
        "stance_power_mean" | "stride_power_mean" => "W",
        "max_modulus" => "1",
        _ => "",
    }
}

/// The summary metrics, in API order.
pub const METRICS: [&str; 13] = [
    "avg_speed",
    "stride_frequency_hz",
    "stride_frequency_rad_s",
    "stride_length",
    "stance_duration",
    "body_amplitude",
    "load_amplitude",
    "peak_load_force",
    "min_load_force",
    "stance_power_mean",
    "stride_power_mean",
    "hip_torque_max",
    "hip_torque_rms",
];

fn col(name: &str) -> String {
    let u = unit(name);
    if u.is_empty() {
        name.to_string()
    } else {
        format!("{name} ({u})")
    }
}

fn num(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x}"),
        _ => String::new(),
    }
}

fn csv_text(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn finished(rec: &JobRecord) -> Result<&Value, ApiError> {
    if rec.status != JobStatus::Succeeded {
        return Err(ApiError::Conflict(format!(
            "job {} is {}; downloads need a succeeded job",
            rec.id,
            rec.status.as_str()
        )));
    }
    rec.result
        .as_ref()
        .ok_or_else(|| ApiError::Internal("succeeded job without a result".into()))
}

fn parse<T: serde::de::DeserializeOwned>(v: &Value) -> Result<T, ApiError> {
    serde_json::from_value(v.clone()).map_err(|e| ApiError::Internal(format!("stored result: {e}")))
}

fn summary_cells(s: &Option<SummaryDto>) -> Vec<String> {
    let v = s.as_ref().and_then(|s| serde_json::to_value(s).ok());
    METRICS
        .iter()
        .map(|m| num(v.as_ref().and_then(|v| v[*m].as_f64())))
        .collect()
}

/// The result as CSV: a header row with units, one row per point, sample or stride.
pub fn csv(rec: &JobRecord) -> Result<String, ApiError> {
    let result = finished(rec)?;
    let mut out = String::new();
    match rec.kind {
        JobKind::Sweep => {
            let r: SweepResult = parse(result)?;
            let mut head: Vec<String> = r.parameters.iter().map(|p| col(p)).collect();
            head.extend(["status", "reason"].map(String::from));
            head.extend(METRICS.iter().map(|m| col(m)));
            head.extend(
                [
                    "speed",
                    "angle_deg",
                    "load_height",
                    "load_velocity",
                    "max_modulus",
                ]
                .map(col),
            );
            let _ = writeln!(out, "{}", head.join(","));
            for p in &r.points {
                let mut row: Vec<String> = r
                    .parameters
                    .iter()
                    .map(|n| num(p.values.get(n).copied()))
                    .collect();
                row.push(p.outcome.status.clone());
                row.push(csv_text(p.outcome.reason.as_deref().unwrap_or("")));
                row.extend(summary_cells(&p.summary));
                let fp = p.fixed_point.as_ref();
                row.push(num(fp.map(|f| f.speed)));
                row.push(num(fp.map(|f| f.angle_deg)));
                row.push(num(fp.and_then(|f| f.load_height)));
                row.push(num(fp.and_then(|f| f.load_velocity)));
                row.push(num(p.max_modulus));
                let _ = writeln!(out, "{}", row.join(","));
            }
        }
        JobKind::Simulation => {
            let r: SimulationResult = parse(result)?;
            if let Some(t) = &r.trajectory {
                let _ = writeln!(out, "t (s),x (m),y (m),vx (m/s),vy (m/s),load_y (m),load_vy (m/s),load_force (N),hip_torque (N·m),phase");
                for i in 0..t.t.len() {
                    let _ = writeln!(
                        out,
                        "{},{},{},{},{},{},{},{},{},{}",
                        t.t[i],
                        t.x[i],
                        t.y[i],
                        t.vx[i],
                        t.vy[i],
                        t.load_y[i],
                        t.load_vy[i],
                        t.load_force[i],
                        t.hip_torque[i],
                        t.phase[i]
                    );
                }
            } else {
                let _ = writeln!(out, "index,t_touchdown (s),t_liftoff (s),duration (s),stance_duration (s),length (m),avg_speed (m/s),peak_load_force (N),min_load_force (N),speed (m/s),angle_deg (deg),load_height (m),load_velocity (m/s)");
                for s in &r.strides {
                    let _ = writeln!(
                        out,
                        "{},{},{},{},{},{},{},{},{},{},{},{},{}",
                        s.index,
                        s.t_touchdown,
                        s.t_liftoff,
                        s.duration,
                        s.stance_duration,
                        s.length,
                        s.avg_speed,
                        s.peak_load_force,
                        s.min_load_force,
                        s.touchdown.speed,
                        s.touchdown.angle_deg,
                        num(s.touchdown.load_height),
                        num(s.touchdown.load_velocity)
                    );
                }
            }
        }
        JobKind::Continuation => {
            let r: ContinuationResult = parse(result)?;
            // the multipliers as in the JSON (largest modulus first), as many
            // columns as the map has dimensions
            let dim = r
                .branches
                .iter()
                .flat_map(|b| &b.points)
                .map(|p| p.eigenvalues.len())
                .max()
                .unwrap_or(0);
            let _ = write!(out, "branch,{},speed (m/s),angle_deg (deg),load_height (m),load_velocity (m/s),max_modulus (1),stable", col(&r.parameter));
            for k in 1..=dim {
                let _ = write!(
                    out,
                    ",eigenvalue_{k}_re,eigenvalue_{k}_im,eigenvalue_{k}_modulus"
                );
            }
            out.push('\n');
            for (b, br) in r.branches.iter().enumerate() {
                for p in &br.points {
                    let f = &p.fixed_point;
                    let _ = write!(
                        out,
                        "{b},{},{},{},{},{},{},{}",
                        p.value,
                        f.speed,
                        f.angle_deg,
                        num(f.load_height),
                        num(f.load_velocity),
                        num(p.max_modulus),
                        p.stable
                    );
                    for k in 0..dim {
                        let e = p.eigenvalues.get(k);
                        let _ = write!(
                            out,
                            ",{},{},{}",
                            num(e.map(|e| e.re)),
                            num(e.map(|e| e.im)),
                            num(e.map(|e| e.modulus))
                        );
                    }
                    out.push('\n');
                }
            }
        }
        JobKind::PoleDesign => {
            let r: PoleDesignResult = parse(result)?;
            let _ = writeln!(out, "outer_diameter_mm (mm),wall_thickness_mm (mm),length_min (m),length_max (m),limited_by_min,limited_by_max,feasible");
            for row in &r.region {
                let _ = writeln!(
                    out,
                    "{},{},{},{},{},{},{}",
                    row.outer_diameter_mm,
                    row.wall_thickness_mm,
                    row.length_min,
                    row.length_max,
                    row.limited_by.length_min,
                    row.limited_by.length_max,
                    row.feasible
                );
            }
        }
        JobKind::FixedPoint => {
            let r: FixedPointResult = parse(result)?;
            let mut head = vec!["converged".to_string(), "period".into()];
            head.extend(
                [
                    "speed",
                    "angle_deg",
                    "load_height",
                    "load_velocity",
                    "max_modulus",
                ]
                .map(col),
            );
            head.extend(METRICS.iter().map(|m| col(m)));
            let _ = writeln!(out, "{}", head.join(","));
            let f = &r.fixed_point;
            let mut row = vec![
                r.converged.to_string(),
                r.period.to_string(),
                num(Some(f.speed)),
                num(Some(f.angle_deg)),
                num(f.load_height),
                num(f.load_velocity),
                num(r.max_modulus),
            ];
            row.extend(summary_cells(&r.summary));
            let _ = writeln!(out, "{}", row.join(","));
        }
        JobKind::Basin => {
            let r: BasinResult = parse(result)?;
            let (xf, yf) = basin_axes(rec);
            let _ = writeln!(out, "{},{},label,period,arrived", col(&xf), col(&yf));
            for (iy, row) in r.labels.iter().enumerate() {
                for (ix, label) in row.iter().enumerate() {
                    let period = usize::try_from(*label)
                        .ok()
                        .and_then(|a| r.periods.get(a))
                        .map_or(String::new(), |k| k.to_string());
                    // empty for results stored before the field existed
                    let arrived = arrived_at(&r, iy, ix).map_or("", |a| if a { "1" } else { "0" });
                    let _ = writeln!(
                        out,
                        "{},{},{label},{period},{arrived}",
                        num(r.x.get(ix).copied()),
                        num(r.y.get(iy).copied())
                    );
                }
            }
        }
    }
    Ok(out)
}

/// The fixed-point fields a plot can show.
const FIXED_POINT_FIELDS: [&str; 4] = ["speed", "angle_deg", "load_height", "load_velocity"];

/// 400 unless `y` is a metric some plot can show (the schema's `PlotMetric`).
pub fn check_metric(y: &str) -> Result<(), ApiError> {
    if y == "max_modulus"
        || y == MULTIPLIERS
        || METRICS.contains(&y)
        || FIXED_POINT_FIELDS.contains(&y)
    {
        Ok(())
    } else {
        Err(ApiError::BadRequest(
            format!(
                "y must be one of {}, max_modulus, {MULTIPLIERS}, {}",
                METRICS.join(", "),
                FIXED_POINT_FIELDS.join(", ")
            ),
            vec![],
        ))
    }
}

/// Colours of branches and attractors, in order.
const PALETTE: [&str; 8] = [
    "#1f5fa8", "#c0392b", "#27ae60", "#8e44ad", "#d35400", "#16a085", "#f39c12", "#2c3e50",
];
/// Whether basin cell `(iy, ix)` arrived at its attractor; `None` for results
/// stored before `arrived` existed.
fn arrived_at(r: &BasinResult, iy: usize, ix: usize) -> Option<bool> {
    r.arrived.get(iy).and_then(|row| row.get(ix)).copied()
}

/// [`PALETTE`] mixed half-way with white: a basin's cells on their way to an
/// attractor (labelled by its capture region) beside those that arrived.
const PALE: [&str; 8] = [
    "#8fafd3", "#df9c95", "#93d6af", "#c6a1d6", "#e9a97f", "#8acfc2", "#f9cd88", "#959ea7",
];

/// A basin map's cell value for cells labelled `i` that have not arrived.
const ON_ITS_WAY: i32 = 1 << 20;

/// The two touchdown fields of a basin's axes, from its (normalized) request.
fn basin_axes(rec: &JobRecord) -> (String, String) {
    let field = |axis: &str| {
        rec.request[axis]["field"]
            .as_str()
            .unwrap_or(axis)
            .to_string()
    };
    (field("x"), field("y"))
}

/// A basin as a map of its cells: one colour per attractor (named by its
/// first touchdown state and period), paler where a cell has not arrived but
/// lies in the attractor's capture region (on its way), grey where the gait
/// fell, cream where undecided — thesis Figures 5.8 and 5.9.
fn basin_svg(r: &BasinResult, xf: &str, yf: &str) -> String {
    let mut categories: Vec<Category> = Vec::new();
    for (i, a) in r.attractors.iter().enumerate() {
        let detail = format!("{:.3} m/s, {:.2}°", a.speed, a.angle_deg);
        categories.push(Category {
            value: i as i32,
            label: format!(
                "attractor {i}, period {}",
                r.periods.get(i).copied().unwrap_or(1)
            ),
            detail: detail.clone(),
            color: PALETTE[i % PALETTE.len()],
        });
        categories.push(Category {
            value: ON_ITS_WAY + i as i32,
            label: format!("on its way to {i}"),
            detail,
            color: PALE[i % PALE.len()],
        });
    }
    categories.push(Category {
        value: crate::analysis::basin::FELL,
        label: "fell".into(),
        detail: String::new(),
        color: "#bbbbbb",
    });
    categories.push(Category {
        value: crate::analysis::basin::UNDECIDED,
        label: "undecided".into(),
        detail: String::new(),
        color: "#f4efe1",
    });
    // results stored before `arrived` existed: every labelled cell as arrived
    let cells: Vec<Vec<i32>> = r
        .labels
        .iter()
        .enumerate()
        .map(|(iy, row)| {
            row.iter()
                .enumerate()
                .map(|(ix, &l)| {
                    if l >= 0 && arrived_at(r, iy, ix) == Some(false) {
                        ON_ITS_WAY + l
                    } else {
                        l
                    }
                })
                .collect()
        })
        .collect();
    category_map(
        &format!("basin of attraction over {xf} × {yf}"),
        &col(xf),
        &col(yf),
        &r.x,
        &r.y,
        &cells,
        &categories,
    )
}

/// The plot of every multiplier's modulus along a continuation's branches.
pub const MULTIPLIERS: &str = "multipliers";

/// A point's multipliers ordered by real part, largest first (then by imaginary
/// part): along a branch with a real spectrum each position follows one
/// multiplier, where an order by modulus would swap them where they cross.
fn by_real_part(e: &[EigenvalueDto]) -> Vec<&EigenvalueDto> {
    let mut v: Vec<&EigenvalueDto> = e.iter().collect();
    v.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
    v
}

fn fixed_point_field(f: &TouchdownDto, y: &str) -> Option<f64> {
    match y {
        "speed" => Some(f.speed),
        "angle_deg" => Some(f.angle_deg),
        "load_height" => f.load_height,
        "load_velocity" => f.load_velocity,
        _ => None,
    }
}

fn metric_of(p: &SweepPointDto, y: &str) -> Option<f64> {
    if y == "max_modulus" {
        return p.max_modulus;
    }
    if FIXED_POINT_FIELDS.contains(&y) {
        return fixed_point_field(p.fixed_point.as_ref()?, y);
    }
    let s = p.summary.as_ref()?;
    serde_json::to_value(s).ok()?.get(y)?.as_f64()
}

/// Every multiplier's modulus along each branch: one curve per position in the
/// order by real part ([`by_real_part`]), solid for the first, dashed after; the
/// unit circle's |λ| = 1 as a grey line.
fn multipliers_chart(r: &ContinuationResult) -> Chart {
    let mut series = vec![];
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for (i, b) in r.branches.iter().enumerate() {
        let dim = b
            .points
            .iter()
            .map(|p| p.eigenvalues.len())
            .max()
            .unwrap_or(0);
        for k in 0..dim {
            let (x, y): (Vec<f64>, Vec<f64>) = b
                .points
                .iter()
                .map(|p| {
                    let m = by_real_part(&p.eigenvalues)
                        .get(k)
                        .map_or(f64::NAN, |e| e.modulus);
                    (p.value, m)
                })
                .unzip();
            lo = x.iter().copied().fold(lo, f64::min);
            hi = x.iter().copied().fold(hi, f64::max);
            series.push(Series {
                label: format!("branch {i} · |λ{}|", k + 1),
                x,
                y,
                color: PALETTE[i % PALETTE.len()],
                dashed: k > 0,
            });
        }
    }
    if lo < hi {
        series.push(Series {
            label: "|λ| = 1".into(),
            x: vec![lo, hi],
            y: vec![1.0, 1.0],
            color: "#999999",
            dashed: true,
        });
    }
    Chart {
        title: "multiplier moduli along the branches (ordered by real part)".into(),
        x_label: col(&r.parameter),
        y_label: "|λ| (1)".into(),
        series,
        bands: vec![],
    }
}

/// The result as an SVG chart; `y` picks the metric of a sweep or continuation.
pub fn svg(rec: &JobRecord, y: Option<&str>) -> Result<String, ApiError> {
    let result = finished(rec)?;
    match rec.kind {
        JobKind::Sweep => {
            let r: SweepResult = parse(result)?;
            let y = y.unwrap_or("peak_load_force");
            check_metric(y)?;
            if y == MULTIPLIERS {
                return Err(ApiError::Conflict(
                    "a sweep keeps only max_modulus per point; continuations plot multipliers"
                        .into(),
                ));
            }
            let p0 = &r.parameters[0];
            if r.parameters.len() == 1 {
                let x: Vec<f64> = r.points.iter().map(|p| p.values[p0]).collect();
                let v: Vec<f64> = r
                    .points
                    .iter()
                    .map(|p| metric_of(p, y).unwrap_or(f64::NAN))
                    .collect();
                Ok(Chart {
                    title: format!("{y} over {p0}"),
                    x_label: col(p0),
                    y_label: col(y),
                    series: vec![Series {
                        label: y.into(),
                        x,
                        y: v,
                        color: "#1f5fa8",
                        dashed: false,
                    }],
                    bands: vec![],
                }
                .svg())
            } else {
                let p1 = &r.parameters[1];
                let (nx, ny) = (r.shape[0], r.shape[1]);
                let xs: Vec<f64> = r.points[..nx].iter().map(|p| p.values[p0]).collect();
                let ys: Vec<f64> = (0..ny).map(|j| r.points[j * nx].values[p1]).collect();
                let z: Vec<Vec<f64>> = (0..ny)
                    .map(|j| {
                        (0..nx)
                            .map(|i| metric_of(&r.points[j * nx + i], y).unwrap_or(f64::NAN))
                            .collect()
                    })
                    .collect();
                Ok(heat_map(
                    &format!("{y} over {p0} × {p1}"),
                    &col(p0),
                    &col(p1),
                    &col(y),
                    &xs,
                    &ys,
                    &z,
                ))
            }
        }
        JobKind::Simulation => {
            let r: SimulationResult = parse(result)?;
            match &r.trajectory {
                Some(t) => {
                    let heights = Chart {
                        title: "Body and load height".into(),
                        x_label: "t (s)".into(),
                        y_label: "height (m)".into(),
                        series: vec![
                            Series {
                                label: "body y".into(),
                                x: t.t.clone(),
                                y: t.y.clone(),
                                color: "#1f5fa8",
                                dashed: false,
                            },
                            Series {
                                label: "load y_u".into(),
                                x: t.t.clone(),
                                y: t.load_y.clone(),
                                color: "#c0392b",
                                dashed: false,
                            },
                        ],
                        bands: vec![],
                    };
                    let force = Chart {
                        title: "Force of the load on the body".into(),
                        x_label: "t (s)".into(),
                        y_label: "force (N)".into(),
                        series: vec![Series {
                            label: "−F_V".into(),
                            x: t.t.clone(),
                            y: t.load_force.clone(),
                            color: "#2c3e50",
                            dashed: false,
                        }],
                        bands: vec![],
                    };
                    Ok(stack(&[heights.svg(), force.svg()]))
                }
                None => {
                    let x: Vec<f64> = r.strides.iter().map(|s| s.index as f64).collect();
                    Ok(Chart {
                        title:
                            "Load force per stride (simulate with sample_hz > 0 for trajectories)"
                                .into(),
                        x_label: "stride".into(),
                        y_label: "force (N)".into(),
                        series: vec![
                            Series {
                                label: "peak".into(),
                                x: x.clone(),
                                y: r.strides.iter().map(|s| s.peak_load_force).collect(),
                                color: "#c0392b",
                                dashed: false,
                            },
                            Series {
                                label: "min".into(),
                                x,
                                y: r.strides.iter().map(|s| s.min_load_force).collect(),
                                color: "#1f5fa8",
                                dashed: false,
                            },
                        ],
                        bands: vec![],
                    }
                    .svg())
                }
            }
        }
        JobKind::Continuation => {
            let r: ContinuationResult = parse(result)?;
            let y = y.unwrap_or("max_modulus");
            check_metric(y)?;
            if METRICS.contains(&y) {
                return Err(ApiError::Conflict(format!(
                    "a continuation has no {y}; plot max_modulus or a fixed-point field"
                )));
            }
            if y == MULTIPLIERS {
                return Ok(multipliers_chart(&r).svg());
            }
            let series = r
                .branches
                .iter()
                .enumerate()
                .map(|(i, b)| Series {
                    label: format!("branch {i}"),
                    x: b.points.iter().map(|p| p.value).collect(),
                    y: b.points
                        .iter()
                        .map(|p| {
                            if y == "max_modulus" {
                                p.max_modulus
                            } else {
                                fixed_point_field(&p.fixed_point, y)
                            }
                            .unwrap_or(f64::NAN)
                        })
                        .collect(),
                    color: PALETTE[i % PALETTE.len()],
                    dashed: false,
                })
                .collect();
            Ok(Chart {
                title: format!("{y} along the branches"),
                x_label: col(&r.parameter),
                y_label: col(y),
                series,
                bands: vec![],
            }
            .svg())
        }
        JobKind::PoleDesign => {
            let r: PoleDesignResult = parse(result)?;
            Ok(r.region_svg)
        }
        JobKind::Basin => {
            let r: BasinResult = parse(result)?;
            let (xf, yf) = basin_axes(rec);
            Ok(basin_svg(&r, &xf, &yf))
        }
        JobKind::FixedPoint => Err(ApiError::Conflict("this job kind has no plot".into())),
    }
}

/// Stacks standalone SVG documents vertically into one.
fn stack(parts: &[String]) -> String {
    let mut out = String::new();
    let h = 440.0 * parts.len() as f64;
    let _ = write!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="720" height="{h}" viewBox="0 0 720 {h}">"#
    );
    for (i, p) in parts.iter().enumerate() {
        let inner = p.trim_end().strip_prefix("<svg ").unwrap_or(p);
        let _ = write!(out, r#"<svg y="{}" {}"#, 440.0 * i as f64, inner);
    }
    out.push_str("</svg>\n");
    out
}
