//! JSON, CSV and text renderings of the core results. Degrees only here, in fields named `_deg`.

use hawkmoth::analysis::averaging::{Averaged, Gauge, Order};
use hawkmoth::analysis::trim::Trim;
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::kinematics::wing_angles;
use hawkmoth::model::params::{Controls, Params};
use hawkmoth::studies::trade::TradePoint;
use hawkmoth::{
    analysis::linearize::{DcSvd, StateSpace, STROKE_PARAMETER_NAMES},
    analysis::numeric::{serialize_rows, Pole},
};
use hawkmoth::{flight::fidelity::Fidelity, integrate::sampled::Trajectory};
use serde::Serialize;
use std::io::Write;

/// `state` of the trim JSON.
#[derive(Debug, Serialize)]
pub struct StateOut {
    u: f64,
    w: f64,
    theta_deg: f64,
    q: f64,
}

/// `controls` of the trim JSON.
#[derive(Debug, Serialize)]
pub struct ControlsOut {
    phi_0_deg: f64,
    alpha_m_deg: f64,
    alpha_0_deg: f64,
}

impl StateOut {
    /// From SI values, θ in radians.
    pub fn new(u: f64, w: f64, theta: f64, q: f64) -> Self {
        StateOut { u, w, theta_deg: theta.to_degrees(), q }
    }
}

impl ControlsOut {
    /// From `[φ₀, α_m, α₀]` in radians.
    pub fn new(c: &Controls) -> Self {
        ControlsOut { phi_0_deg: c[0].to_degrees(), alpha_m_deg: c[1].to_degrees(), alpha_0_deg: c[2].to_degrees() }
    }
}

/// Values as a JSON object, each under its name (in order).
pub fn named(names: &[&str], values: &[f64]) -> serde_json::Value {
    names.iter().zip(values).map(|(n, v)| (n.to_string(), serde_json::json!(v))).collect()
}

/// The names of a state vector by its length: the body's `[u, w, θ, q]`, Model 3's with the flap angle and
/// rate, and with the flap loop's two integrator states.
const STATE_NAMES_8: [&str; 8] = ["u", "w", "theta", "q", "phi", "phi_dot", "xi_1", "xi_2"];

/// A state vector as a JSON object named by its quantities (SI units, radians: m/s, m/s, rad, rad/s, rad,
/// rad/s, ...), so that no reader has to know the order.
pub fn state_json(x: &[f64]) -> serde_json::Value {
    named(&STATE_NAMES_8[..x.len().min(8)], x)
}

/// Complex numbers `(re, im)` (Floquet multipliers) as `{re, im, modulus}` objects.
pub fn complex_json(z: &[(f64, f64)]) -> serde_json::Value {
    z.iter().map(|(re, im)| serde_json::json!({"re": re, "im": im, "modulus": re.hypot(*im)})).collect()
}

/// A step command as JSON, by the names every interface gives it.
pub fn command_json(refs: &[f64; 3]) -> serde_json::Value {
    named(&hawkmoth::flight::summary::COMMAND_NAMES, refs)
}

/// What a text output adds for the averaging's coordinates: nothing for the thesis's.
fn coordinates_text(averaging: &str) -> String {
    match averaging {
        "momentum" => ", momentum coordinates: the state is the beat mean".into(),
        _ => String::new(),
    }
}

/// `hawkmoth trim --json`.
#[derive(Debug, Serialize)]
pub struct TrimOut {
    model: &'static str,
    order: u32,
    /// Second order's transformation (absent for first order).
    #[serde(skip_serializing_if = "Option::is_none")]
    gauge: Option<&'static str>,
    /// Which variables were averaged: `velocity` (the thesis's) or `momentum`.
    averaging: &'static str,
    state: StateOut,
    controls: ControlsOut,
    residual: f64,
    iterations: usize,
}

impl TrimOut {
    /// From a core trim of `avg`.
    pub fn new(avg: &Averaged, t: &Trim) -> Self {
        let [u, w, th, q] = t.state;
        let [p0, am, a0] = t.controls;
        TrimOut {
            model: avg.plant().model().name(),
            order: avg.order().number(),
            gauge: (avg.order() == Order::Second).then_some(match avg.gauge() {
                Gauge::Stroboscopic => "stroboscopic",
                Gauge::Mean => "mean",
            }),
            averaging: avg.coordinates().name(),
            state: StateOut { u, w, theta_deg: th.to_degrees(), q },
            controls: ControlsOut {
                phi_0_deg: p0.to_degrees(),
                alpha_m_deg: am.to_degrees(),
                alpha_0_deg: a0.to_degrees(),
            },
            residual: t.residual,
            iterations: t.iterations,
        }
    }

    /// Human-readable form.
    pub fn text(&self) -> String {
        format!(
            "model {} (averaging order {}{})\nstate    u = {:.4} m/s  w = {:.4} m/s  theta = {:.3} deg  q = {:.4} rad/s\n\
             controls phi_0 = {:.4} deg  alpha_m = {:.4} deg  alpha_0 = {:.4} deg\nresidual {:.2e} ({} Newton iterations)",
            self.model,
            self.order,
            match self.gauge {
                // The stroboscopic gauge's averaged state is the state at mid-downstroke of the orbit
                // whose beat mean is the hover (or the flight) asked for.
                Some("stroboscopic") => ", stroboscopic gauge: the averaged state is the state at mid-downstroke".into(),
                Some(g) => format!(", {g} gauge"),
                None => coordinates_text(self.averaging),
            },
            self.state.u,
            self.state.w,
            self.state.theta_deg,
            self.state.q,
            self.controls.phi_0_deg,
            self.controls.alpha_m_deg,
            self.controls.alpha_0_deg,
            self.residual,
            self.iterations
        )
    }
}

/// `hawkmoth linearize --json`.
#[derive(Debug, Serialize)]
pub struct LinearOut {
    model: &'static str,
    order: u32,
    averaging: &'static str,
    states: [&'static str; 4],
    state_units: [&'static str; 4],
    inputs: [&'static str; 3],
    outputs: [&'static str; 3],
    #[serde(rename = "A", serialize_with = "serialize_rows")]
    a: nalgebra::Matrix4<f64>,
    #[serde(rename = "B", serialize_with = "serialize_rows")]
    b: nalgebra::SMatrix<f64, 4, 3>,
    #[serde(rename = "C", serialize_with = "serialize_rows")]
    c: nalgebra::SMatrix<f64, 3, 4>,
    #[serde(rename = "D", serialize_with = "serialize_rows")]
    d: nalgebra::Matrix3<f64>,
    /// The steady wind's disturbance columns, per m/s of [horizontal, vertical] wind.
    #[serde(rename = "B_wind", serialize_with = "serialize_rows")]
    b_wind: nalgebra::SMatrix<f64, 4, 2>,
    poles: Vec<Pole>,
    operating_point: TrimOut,
    dc_svd: Option<DcSvd>,
    /// d[X, Z, M]/d[omega, beta, phi_m, phi_0, alpha_m, alpha_0] (N, N m per rad or per rad/s).
    stroke_jacobian: StrokeJacobianOut,
}

/// The eq. 4.7 Jacobian with its labels.
#[derive(Debug, Serialize)]
pub struct StrokeJacobianOut {
    rows: [&'static str; 3],
    columns: [&'static str; 6],
    units: &'static str,
    #[serde(serialize_with = "serialize_rows")]
    values: nalgebra::SMatrix<f64, 3, 6>,
}

impl LinearOut {
    /// From a core state-space model of `avg`.
    pub fn new(
        avg: &Averaged,
        ss: &StateSpace,
        svd: Option<DcSvd>,
        jac: nalgebra::SMatrix<f64, 3, 6>,
    ) -> hawkmoth::Result<Self> {
        Ok(LinearOut {
            model: avg.plant().model().name(),
            order: avg.order().number(),
            averaging: avg.coordinates().name(),
            states: ss.states,
            state_units: ss.state_units,
            inputs: ss.inputs,
            outputs: ss.outputs,
            a: ss.a,
            b: ss.b,
            c: ss.c,
            d: ss.d,
            b_wind: ss.b_wind,
            poles: ss.poles()?,
            operating_point: TrimOut::new(avg, &ss.operating_point),
            dc_svd: svd,
            stroke_jacobian: StrokeJacobianOut {
                rows: ["X", "Z", "M"],
                columns: STROKE_PARAMETER_NAMES,
                units: "N or N m per rad (omega: per rad/s)",
                values: jac,
            },
        })
    }

    /// Human-readable form.
    pub fn text(&self) -> String {
        let mut s = format!(
            "model {} (averaging order {}{}), states [u, w, theta, q], inputs [phi_0, alpha_m, alpha_0]\n",
            self.model,
            self.order,
            coordinates_text(self.averaging)
        );
        s += "A =\n";
        for r in self.a.row_iter() {
            s += &format!("  {}\n", r.iter().map(|v| format!("{v:>11.4}")).collect::<String>());
        }
        s += "B =\n";
        for r in self.b.row_iter() {
            s += &format!("  {}\n", r.iter().map(|v| format!("{v:>11.3}")).collect::<String>());
        }
        s += "poles:\n";
        for p in &self.poles {
            s += &format!("  {:>9.4} {:+9.4}j   damping {:>7.4}   wn {:>8.4} rad/s\n", p.re, p.im, p.damping, p.wn);
        }
        if let Some(svd) = &self.dc_svd {
            s += &format!("DC singular values: {:.4} {:.4} {:.4}\n", svd.sigma[0], svd.sigma[1], svd.sigma[2]);
        }
        s
    }
}

/// `hawkmoth sweep --json`.
#[derive(Debug, Serialize)]
pub struct SweepOut<'a> {
    model: &'static str,
    study: &'static str,
    value_meaning: &'static str,
    points: Vec<SweepPointOut<'a>>,
}

/// One point of `hawkmoth sweep --json`: the trim controls named and in degrees, as `trim --json` gives them.
#[derive(Debug, Serialize)]
struct SweepPointOut<'a> {
    value: f64,
    controls: ControlsOut,
    poles: &'a [Pole],
    max_abs_q_3_beats: f64,
}

impl<'a> SweepOut<'a> {
    /// From the core study.
    pub fn new(model: Model, study: &'static str, points: &'a [TradePoint]) -> Self {
        let value_meaning = if study == "hinge-offset" { "fraction of nominal l1" } else { "I_by (kg m^2)" };
        let points = points
            .iter()
            .map(|p| SweepPointOut {
                value: p.value,
                controls: ControlsOut::new(&p.controls),
                poles: &p.poles,
                max_abs_q_3_beats: p.max_abs_q_3_beats,
            })
            .collect();
        SweepOut { model: model.name(), study, value_meaning, points }
    }

    /// Human-readable form: one line per point with the unstable pair.
    pub fn text(&self) -> String {
        let mut s = format!("{} sweep, model {} ({})\n", self.study, self.model, self.value_meaning);
        for p in &self.points {
            let unstable: Vec<String> = p
                .poles
                .iter()
                .filter(|z| z.re > 0.0 && z.im >= 0.0)
                .map(|z| format!("{:.3}±{:.3}j (wn {:.2})", z.re, z.im, z.wn))
                .collect();
            s += &format!(
                "  {:<10} alpha_m {:>7.3} deg  unstable {}  max|q| {:.2} rad/s\n",
                value_text(p.value),
                p.controls.alpha_m_deg,
                unstable.join(", "),
                p.max_abs_q_3_beats
            );
        }
        s
    }
}

/// A value as a reader writes it: the shortest text of the value to six significant digits, without an
/// exponent between 0.001 and 100 000 (0.9, 26.2), with one outside (1e-7, 2.5e-5).
pub fn value_text(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let rounded: f64 = format!("{v:.5e}").parse().unwrap_or(v);
    if (1e-3..1e5).contains(&rounded.abs()) {
        format!("{rounded}")
    } else {
        format!("{rounded:e}")
    }
}

/// One row of `hawkmoth params`.
#[derive(Debug, Serialize)]
pub struct ParamRow {
    /// Name.
    pub name: &'static str,
    /// Default, in the unit below.
    pub default: f64,
    /// Unit.
    pub unit: &'static str,
    /// Description.
    pub description: &'static str,
}

/// Every parameter with its default.
pub fn param_rows() -> Vec<ParamRow> {
    let p = Params::default();
    hawkmoth::model::params::all_parameters()
        .map(|s| ParamRow { name: s.name, default: s.get(&p), unit: s.unit, description: s.description })
        .collect()
}

/// One CSV row: `prefix`, the time, then the values, each as the shortest text that reads back to the same
/// double, with an exponent when small or large (`9.46e-16`, not sixteen zeros). The time is written exactly
/// too (a grid time `k h` can read `0.009999999999999998`): the other interfaces carry the same double.
pub fn csv_row(out: &mut dyn Write, prefix: &str, t: f64, values: &[f64]) -> std::io::Result<()> {
    write!(out, "{prefix}{t:?}")?;
    for v in values {
        write!(out, ",{v:?}")?;
    }
    writeln!(out)
}

/// Writes a trajectory as CSV: `time,u,w,theta,q` (absolute, SI, radians), plus `phi,alpha` (rad) for
/// the periodic fidelity.
pub fn write_csv(
    out: &mut dyn Write,
    plant: &Plant,
    fid: Fidelity,
    tr: &Trajectory,
    c: &Controls,
) -> std::io::Result<()> {
    let periodic = fid == Fidelity::Periodic;
    writeln!(out, "time,u,w,theta,q{}", if periodic { ",phi,alpha" } else { "" })?;
    let stroke = plant.stroke(c);
    for s in &tr.samples {
        let [u, w, th, q] = s.x;
        if periodic {
            let a = wing_angles(&stroke, s.t);
            csv_row(out, "", s.t, &[u, w, th, q, a.phi, a.alpha])?;
        } else {
            csv_row(out, "", s.t, &[u, w, th, q])?;
        }
    }
    Ok(())
}

/// Model 3's open-loop samples: time, body state, flap angle and rate, wing pitch and the motor torque per
/// wing.
pub fn write_driven_csv(
    out: &mut dyn Write,
    body: &Plant,
    c: &Controls,
    samples: &[hawkmoth::analysis::driven::DrivenSample],
) -> std::io::Result<()> {
    writeln!(out, "time,u,w,theta,q,phi,phi_dot,alpha,hinge_torque")?;
    let stroke = body.stroke(c);
    for s in samples {
        let [u, w, th, q, phi, phi_dot] = s.x;
        let alpha = wing_angles(&stroke, s.t).alpha;
        csv_row(out, "", s.t, &[u, w, th, q, phi, phi_dot, alpha, s.torque])?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::value_text;

    #[test]
    fn values_read_as_a_person_writes_them() {
        for (v, text) in
            [(0.9, "0.9"), (1.0, "1"), (1e-7, "1e-7"), (2.5e-5, "2.5e-5"), (26.197_46, "26.1975"), (0.0, "0")]
        {
            assert_eq!(value_text(v), text, "{v}");
        }
    }
}
