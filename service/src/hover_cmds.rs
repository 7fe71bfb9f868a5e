//! The commands on the exact hover of the time-periodic model: `trim --periodic` and `floquet`.

use crate::output::{ControlsOut, StateOut};
use crate::support::{emit, plant, print_json, ModelArgs, Result};
use hawkmoth::analysis::averaging::Averaged;
use hawkmoth::analysis::beatmap::{exact_level_flight, ExactHover};
use hawkmoth::analysis::trim::trim;
use hawkmoth::control::Weights;
use hawkmoth::flight::hover::{closed_loop_floquet, ClosedLoopFloquet, Feedback};
use hawkmoth::vehicle::spec::{design_controller, ControllerSpec};
use hawkmoth::{analysis::linearize::linearize, analysis::numeric::Pole};
use serde::Serialize;

/// `hawkmoth trim --periodic --json`.
#[derive(Debug, Serialize)]
pub struct ExactTrimOut {
    model: &'static str,
    /// `"periodic"`: hover (or level flight) on the exact periodic orbit.
    trim: &'static str,
    steps_per_beat: usize,
    /// Beat mean of the state on the orbit.
    state: StateOut,
    controls: ControlsOut,
    /// Where the orbit is at mid-downstroke (`t = kT`): `u, w, theta (rad), q`.
    orbit_start: serde_json::Value,
    /// Peak-to-peak pitch rate over a beat (rad/s).
    q_ripple: f64,
    /// Floquet exponents of the orbit (1/s, rad/s).
    floquet_exponents: Vec<Pole>,
    residual: f64,
    iterations: usize,
    /// The first-order averaged trim's controls, for comparison.
    averaged_controls: ControlsOut,
}

fn controls_out(c: &[f64; 3]) -> ControlsOut {
    ControlsOut::new(c)
}

/// `hawkmoth trim --periodic`.
pub fn exact_trim_cmd(m: &ModelArgs, speed: f64, steps_per_beat: usize, json: bool) -> Result<()> {
    let p = plant(m)?;
    let avg = Averaged::first(p.clone());
    let t = trim(&avg, 0.0)?;
    let h: ExactHover = exact_level_flight(&p, speed, steps_per_beat)?;
    let [u, w, th, q] = h.map.mean;
    let out = ExactTrimOut {
        model: p.model().name(),
        trim: "periodic",
        steps_per_beat,
        state: StateOut::new(u, w, th, q),
        controls: controls_out(&h.controls),
        orbit_start: crate::output::state_json(&h.map.start),
        q_ripple: h.q_ripple,
        floquet_exponents: h.map.exponents()?,
        residual: h.residual,
        iterations: h.iterations,
        averaged_controls: controls_out(&t.controls),
    };
    if json {
        return print_json(&out);
    }
    let d = h.controls.map(f64::to_degrees);
    emit(&format!(
        "model {} on its exact periodic orbit ({steps_per_beat} RK4 steps per beat)\n\
         beat mean u = {u:.2e} m/s  w = {w:.2e} m/s  theta = {:.3} deg\n\
         controls phi_0 = {:.4} deg  alpha_m = {:.4} deg  alpha_0 = {:.4} deg  (averaged trim alpha_m = {:.4} deg)\n\
         orbit start u = {:.5} w = {:.5} theta = {:.4} deg q = {:.4} rad/s; q ripple {:.2} rad/s peak to peak\n\
         residual {:.2e} ({} Newton iterations)",
        p.model().name(),
        th.to_degrees(),
        d[0],
        d[1],
        d[2],
        t.controls[1].to_degrees(),
        h.map.start[0],
        h.map.start[1],
        h.map.start[2].to_degrees(),
        h.map.start[3],
        h.q_ripple,
        h.residual,
        h.iterations
    ))
}

/// One feedback kind's closed loop in the `floquet` output.
#[derive(Debug, Serialize)]
struct ClosedLoopOut {
    feedback: &'static str,
    /// `None` when the closed loop has no periodic orbit near hover (the error says why).
    floquet: Option<ClosedLoopFloquet>,
    error: Option<String>,
}

/// `hawkmoth floquet`: the periodic orbit at the averaged trim (how far averaging is from the truth),
/// the exact hover with its beat map, and the closed-loop multipliers of the three feedback kinds.
pub fn floquet(m: &ModelArgs, steps_per_beat: usize, json: bool) -> Result<()> {
    let p = plant(m)?;
    let avg = Averaged::first(p.clone());
    let t = trim(&avg, 0.0)?;
    let ss = linearize(&avg, &t);
    let guess = avg.periodic_start(&t.state, &t.controls)?;
    let orbit = hawkmoth::analysis::floquet::periodic_orbit(&p, &t.controls, &guess, steps_per_beat)?;
    let spec = ControllerSpec {
        feedback: Some(Feedback::BeatMap),
        steps_per_beat,
        ..ControllerSpec::averaged(*p.params(), p.model(), Weights::default())
    };
    let c = design_controller(&spec)?.into_hover()?;
    let h = &c.hover;
    let closed: Vec<ClosedLoopOut> = Feedback::ALL
        .iter()
        .map(|&fb| match closed_loop_floquet(&p, &c.with_feedback(fb)) {
            Ok(f) => ClosedLoopOut { feedback: fb.name(), floquet: Some(f), error: None },
            Err(e) => ClosedLoopOut { feedback: fb.name(), floquet: None, error: Some(e.to_string()) },
        })
        .collect();
    let out = serde_json::json!({
        "model": p.model().name(),
        "steps_per_beat": steps_per_beat,
        "trim_controls": crate::output::ControlsOut::new(&t.controls),
        "periodic_trim_controls": crate::output::ControlsOut::new(&h.controls),
        "orbit_start": crate::output::state_json(&orbit.start),
        "orbit_beat_mean": crate::output::state_json(&orbit.beat_mean),
        "orbit_q_ripple": orbit.q_ripple,
        "floquet_multipliers": crate::output::complex_json(&orbit.multipliers),
        "floquet_exponents": orbit.exponents,
        "averaged_poles": ss.poles()?,
        "residual": orbit.residual,
        "exact_hover": {
            "controls": crate::output::ControlsOut::new(&h.controls),
            "orbit_start": crate::output::state_json(&h.map.start),
            "beat_mean": crate::output::state_json(&h.map.mean),
            "q_ripple": h.q_ripple,
            "beat_map": &h.map,
            "floquet_multipliers": crate::output::complex_json(&h.map.multipliers()?),
            "floquet_exponents": h.map.exponents()?,
        },
        "lift_peak": {"alpha_m_deg": c.lift_peak.alpha_m.to_degrees(), "climb_speed": c.lift_peak.climb_speed},
        "beat_servo": {"k": hawkmoth::analysis::numeric::rows(&c.beat.k), "multipliers": crate::output::complex_json(&c.beat.multipliers), "riccati_residual": c.beat.riccati_residual},
        "closed_loop": closed,
    });
    if json {
        return print_json(&out);
    }
    let mut s = format!(
        "model {}: periodic orbit at the averaged hover trim controls: beat mean u = {:.4} m/s, w = {:.4} m/s, q ripple {:.2} rad/s peak to peak\n",
        p.model().name(),
        orbit.beat_mean[0],
        orbit.beat_mean[1],
        orbit.q_ripple
    );
    s += &format!(
        "hover on the exact orbit needs alpha_m = {:.3} deg (averaged trim {:.3} deg); lift peak alpha_m = {:.2} deg, fastest steady climb {:.3} m/s\n",
        h.controls[1].to_degrees(),
        t.controls[1].to_degrees(),
        c.lift_peak.alpha_m.to_degrees(),
        c.lift_peak.climb_speed
    );
    s += "Floquet exponent at the averaged trim   at the exact hover      averaged pole\n";
    for ((f, e), a) in orbit.exponents.iter().zip(h.map.exponents()?.iter()).zip(ss.poles()?.iter()) {
        s += &format!(
            "{:>9.3} {:+9.3}j            {:>9.3} {:+9.3}j    {:>9.3} {:+9.3}j\n",
            f.re, f.im, e.re, e.im, a.re, a.im
        );
    }
    s += "closed loop at hover (default weights): largest Floquet multiplier\n";
    for c in &closed {
        match (&c.floquet, &c.error) {
            (Some(f), _) => {
                s += &format!("  {:<11} |mu| = {:.4} (dimension {})\n", c.feedback, f.spectral_radius, f.dimension)
            }
            (None, Some(e)) => s += &format!("  {:<11} {e}\n", c.feedback),
            _ => {}
        }
    }
    emit(s.trim_end())
}
