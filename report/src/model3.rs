//! The Model 3 part of the reproduction report: the motor-driven wing of the thesis's section 2.2.4 and its
//! hierarchical controller (section 5.4, Fig. 5.32). The thesis has no numbers for it; everything here is
//! ours, produced by the same calls as `hawkmoth model3`.

use crate::flight::Lines;
use hawkmoth::control::flap_loop::{FlapLoop, State8};
use hawkmoth::control::Weights;
use hawkmoth::flight::hover::{closed_loop_floquet, design_hover, Feedback};
use hawkmoth::flight::model3::{closed_loop_floquet3, fly3, hover3_from, hover_drive_from, tracking_error};
use hawkmoth::flight::scenario::Scenario;
use hawkmoth::integrate::stepper::Stepper;
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::kinematics::wing_angles;
use hawkmoth::model::model3::{Actuator, Plant3};
use hawkmoth::model::params::Params;
use hawkmoth_service::support::CliError;

type Result<T> = std::result::Result<T, CliError>;

/// Writes the section.
pub fn section(d: &mut impl Lines, base: &Params) -> Result<()> {
    let act = Actuator::default_for(base)?;
    let m3 = Plant3::new(*base, act)?;
    let m2 = Plant::new(*base, Model::M2)?;
    let w = base.stroke.omega();
    d.line("## Model 3: the motor-driven wing (section 2.2.4, Fig. 5.32)");
    d.line("");
    d.line("The thesis derives Model 3 — the flap angle a state, the hinge torque the input — but gives neither");
    d.line("actuator values nor results, so there is nothing to compare with: every number below is ours");
    d.line("(`hawkmoth model3`). The flap row is derived from the wing's moment balance about its hinge (the");
    d.line("printed matrix leaves `m68` undefined); the assembled mass matrix is symmetric, with `φ` on the");
    d.line("stroke the body accelerations are Model 2's, and the momentum of body plus wings is conserved with a");
    d.line("driven, spring-loaded flap (tests).");
    d.line("");
    d.line(&format!(
        "The drive (eq. 5.2, per wing) is chosen as resonant flapping drives are built: rotor inertia `J` equal to the \
         wing's flap inertia `I_w = M_w (b²/3 + c²/24)` = {:.3e} kg m², a spring `K = (I_w + J) ω²` = {:.3e} N m/rad \
         tuning the wing and rotor to {} Hz, and a loss `B` = {:.3e} N m s/rad for a mechanical quality factor of 5 \
         without air.",
        act.inertia,
        act.stiffness,
        base.stroke.frequency_hz,
        act.damping
    ));
    d.line("");
    // Model 2's exact hover at 200 steps per beat: the stroke the drive report flies and the start of the
    // stiff-limit comparison below.
    let h200 = hawkmoth::analysis::beatmap::hover(&m2, 200)?;
    let r = hover_drive_from(base, &act, &h200)?;
    d.line("What the drives must deliver to fly Model 2's exact hover stroke (inverse dynamics of the flap row), and");
    d.line("what the wings' pitch actuators deliver to hold the prescribed `α(t)` (the moment balance about the pitch");
    d.line("axis; the wing's C.G. lies on it). The peak torque is the continuous stroke's: the largest grid sample");
    d.line("refined between its neighbours by golden section.");
    d.line("");
    d.header(&[
        "drive",
        "peak torque per wing (mN m)",
        "RMS torque (mN m)",
        "flap drives, net (W)",
        "flap drives, positive (W)",
        "pitch actuators, net (W)",
        "net power, all (W)",
    ]);
    for (name, p) in [("with the spring", r.with_spring), ("without the spring (K = 0)", r.without_spring)] {
        d.row(&[
            name.into(),
            format!("{:.3}", 1e3 * p.peak_torque),
            format!("{:.3}", 1e3 * p.rms_torque),
            format!("{:.4}", p.mean_power),
            format!("{:.4}", p.positive_power),
            format!("{:.4}", p.pitch_power),
            format!("{:.4}", p.net_power),
        ]);
    }
    d.line("");
    d.line(&format!(
        "The spring leaves the net power (what the air and the loss absorb) unchanged and saves {:.4} W of positive \
         power ({:.0} %) and {:.0} % of the peak torque: without it the drive accelerates the wing's inertia twice per \
         beat. The pitch actuators' net power, {:.4} W, counts in the net power: the balance of all the power put \
         in against the air's dissipation at the centres of pressure, the drive's loss and gravity's work closes \
         to 1e-9 (test `flight::model3`). On the grid's samples alone the peak torque without the spring is {:.3} mN m.",
        r.spring_saves,
        100.0 * r.spring_saves / r.without_spring.positive_power,
        100.0 * (1.0 - r.with_spring.peak_torque / r.without_spring.peak_torque),
        r.with_spring.pitch_power,
        1e3 * r.without_spring.peak_sampled_torque
    ));
    d.line("");
    d.line(
        "The flap moment and the air's inertia are modelled simply; two refinements are options (`--param`), off by",
    );
    d.line("default. `blade_element_flap_moment=1` takes the flap moment's arm from blade elements, `r̂₃³/r̂₂² · b`");
    d.line("(the force grows as the local speed squared, so its moment as `r³`; `r̂₃` from Ellington's correlation");
    d.line("`r̂₃ = 0.929 r̂₂^0.732`, 0.580), instead of the force's point of application `r̂₂ · b`.");
    d.line("`flap_added_mass=1` adds the air's added mass to the flap row: strip theory for the plate's flapping");
    d.line(
        "motion normal to itself, `I_a sin²α` with `I_a = ρ π c² b³ / 12` (its pitch-rotation share and its reaction",
    );
    d.line("on the body left out). The same stroke's drive under each:");
    d.line("");
    d.header(&[
        "flap aerodynamics",
        "peak torque, with the spring (mN m)",
        "peak torque, without (mN m)",
        "flap drives, net (W)",
        "net power, all (W)",
    ]);
    let mut rows = Vec::new();
    for (name, blade, added) in [
        ("the force's point, no added mass (default)", false, false),
        ("blade-element moment arm", true, false),
        ("added mass", false, true),
        ("both", true, true),
    ] {
        let mut p = *base;
        p.vehicle.blade_element_flap_moment = blade;
        p.vehicle.flap_added_mass = added;
        rows.push((name, hover_drive_from(&p, &act, &h200)?));
    }
    let d0 = rows[0].1;
    let pct = |v: f64, v0: f64| format!("{} %", crate::format::signed(100.0 * (v / v0 - 1.0), 0));
    for (name, q) in &rows {
        d.row(&[
            (*name).into(),
            format!(
                "{:.3} ({})",
                1e3 * q.with_spring.peak_torque,
                pct(q.with_spring.peak_torque, d0.with_spring.peak_torque)
            ),
            format!(
                "{:.3} ({})",
                1e3 * q.without_spring.peak_torque,
                pct(q.without_spring.peak_torque, d0.without_spring.peak_torque)
            ),
            format!("{:.4} ({})", q.with_spring.mean_power, pct(q.with_spring.mean_power, d0.with_spring.mean_power)),
            format!("{:.4} ({})", q.with_spring.net_power, pct(q.with_spring.net_power, d0.with_spring.net_power)),
        ]);
    }
    d.line("");
    d.line("The added mass stores and returns energy, so it leaves the power alone and raises the torque; it also");
    d.line(&format!(
        "detunes the resonant drive, whose spring is tuned to the wing's and rotor's inertia alone: the air adds \
         {:.0} % of the wing's flap inertia at the hover's mean `sin²α`.",
        100.0 * added_share(base, &h200.controls)
    ));
    d.line("");
    d.line(
        "The inner loop tracks `φ₀ − φ_m sin ωt` with state feedback and the resonant internal model `1/(s² + ω²)`,",
    );
    d.line("its four closed-loop roots at `−λ`; the outer loop is the beat-map LQ servo designed on Model 2 (which is");
    d.line("Model 3 with a perfect inner loop). Model 3's own hover (beat-mean `u = w = 0`, `θ = 90°`, inner loop");
    d.line("closed) and its Floquet multipliers, as the inner loop stiffens:");
    d.line("");
    let outer = design_hover(&m2, &Weights::default(), Feedback::BeatMap, 100)?;
    let m2_open = outer.hover.map.multipliers()?[0];
    let m2_closed = closed_loop_floquet(&m2, &outer)?.spectral_radius;
    d.header(&[
        "inner loop λ",
        "hover α_m (deg)",
        "flap tracking: amplitude / phase error",
        "dominant open-loop multiplier",
        "closed-loop spectral radius",
    ]);
    let mut nominal = None;
    for mult in [2.0, 4.0, 8.0] {
        let lp = FlapLoop::design(&m3, mult * w)?;
        let h = hover3_from(&m3, &lp, &outer.hover)?;
        let (amp, phase) = tracking_error(&m3, &lp, &h.controls, &h.start, 100)?;
        let closed = closed_loop_floquet3(&m3, &lp, &outer, &h)?;
        let m = h.multipliers[0];
        d.row(&[
            format!("{mult} ω"),
            format!("{:.3}", h.controls[1].to_degrees()),
            format!("{} % / {}°", crate::format::signed(100.0 * amp, 4), crate::format::signed(phase, 4)),
            format!("{:.4} {:+.4}j", m.0, m.1.abs()),
            format!("{:.4}", closed.spectral_radius),
        ]);
        if nominal.is_none() {
            nominal = Some((lp, h));
        }
    }
    d.row(&[
        "Model 2 (perfect)".into(),
        format!("{:.3}", outer.hover.controls[1].to_degrees()),
        "–".into(),
        format!("{:.4} {:+.4}j", m2_open.0, m2_open.1.abs()),
        format!("{m2_closed:.4}"),
    ]);
    d.line("");
    d.line("At 100 steps per beat RK4 holds the inner loop up to λ = 8 ω (λh = 0.5). The body trajectory converges");
    d.line("to Model 2's as λ grows: the body-state difference after two beats from the same state on Model 2's");
    d.line("hover orbit, at 200 steps per beat:");
    d.line("");
    d.header(&["inner loop λ", "norm of Δ[u, w, θ, q] after 2 beats (m/s, rad, rad/s)"]);
    let c = h200.controls;
    let start = h200.map.start;
    let mut s2 = Stepper::new(m3.period(), 200, start);
    for _ in 0..400 {
        s2.step(&|t, x| m2.rhs(t, x, &c))?;
    }
    let x2 = *s2.state();
    let a0 = wing_angles(&m2.stroke(&c), 0.0);
    for mult in [2.0, 4.0, 8.0, 16.0] {
        let lp = FlapLoop::design(&m3, mult * w)?;
        let x0: State8 = [start[0], start[1], start[2], start[3], a0.phi, a0.phi_dot, 0.0, 0.0];
        let mut s8 = Stepper::new(m3.period(), 200, x0);
        for _ in 0..400 {
            s8.step(&|t, y| lp.rhs(&m3, t, y, &c, hawkmoth::model::wind::Air::STILL))?;
        }
        let x = *s8.state();
        let e = (0..4).map(|i| (x[i] - x2[i]).powi(2)).sum::<f64>().sqrt();
        d.row(&[format!("{mult} ω"), format!("{e:.3e}")]);
    }
    d.line("");
    let (lp, h) = nominal.expect("the loop above ran");
    d.line("The hierarchical closed loop (λ = 2 ω) on the time-periodic Model 3, steps from Model 3's hover, beat");
    d.line("means over the last 3 beats of 5 s (`hawkmoth model3 --command …`):");
    d.line("");
    d.header(&["command", "beat-mean u (m/s)", "beat-mean w (m/s)", "peak torque per wing (mN m)"]);
    for (name, r) in [
        ("hold hover", [0.0, 0.0, 0.0]),
        ("w = +0.3 m/s", [0.0, 0.3, 0.0]),
        ("w = −0.3 m/s", [0.0, -0.3, 0.0]),
        ("u = −0.3 m/s (descend)", [-0.3, 0.0, 0.0]),
        ("u = +0.05 m/s (climb)", [0.05, 0.0, 0.0]),
    ] {
        let (run, torque) = fly3(&m3, &lp, &outer, &h.start, &Scenario::step(r, 5.0))?;
        let (u, w) = match (&run.diverged, run.final_beat_mean(m3.period(), 3)) {
            (None, Some(m)) => (crate::format::signed(m[0], 4), crate::format::signed(m[1], 4)),
            _ => ("diverged".into(), "diverged".into()),
        };
        let peak = torque.iter().map(|t| t.abs()).fold(0.0, f64::max);
        d.row(&[name.into(), u, w, format!("{:.3}", 1e3 * peak)]);
    }
    let amp = outer.with_feedback(Feedback::BeatMapAmplitude);
    let (run, torque) = fly3(&m3, &lp, &amp, &h.start, &Scenario::step([0.3, 0.0, 0.0], 5.0))?;
    let (u, w) = match (&run.diverged, run.final_beat_mean(m3.period(), 3)) {
        (None, Some(m)) => (crate::format::signed(m[0], 4), crate::format::signed(m[1], 4)),
        _ => ("diverged".into(), "diverged".into()),
    };
    let peak = torque.iter().map(|t| t.abs()).fold(0.0, f64::max);
    let da = run.samples.last().and_then(|s| s.d_phi_m).unwrap_or(f64::NAN).to_degrees();
    d.row(&[format!("u = +0.3 m/s (climb; φ_m a fourth control, {da:+.2}°)"), u, w, format!("{:.3}", 1e3 * peak)]);
    d.line("");
    d.line("Model 2's three-control envelope climbs at about 0.1 m/s (the lift peak of α_m, above; Model 3's own");
    d.line("envelope is not computed yet); with the flap amplitude as a fourth outer control, commanded to the inner");
    d.line("loop's reference amplitude, Model 3 climbs at 0.3 m/s");
    d.line("(`hawkmoth model3 --feedback beat-map-amplitude --command u_ref=0.3`).");
    d.line("");
    d.line(
        "Model 3 flies in the closed-loop FMU (`model = 3`) and open loop in `HawkmothDrivenPlant`; it has no averaged",
    );
    d.line("model (averaging and the averaged trims are Models 1 and 2's).");
    d.line("");
    Ok(())
}

/// The added flap inertia as a share of the wing's own, at the beat mean of `sin²α` over the hover stroke.
fn added_share(base: &Params, controls: &hawkmoth::model::params::Controls) -> f64 {
    let stroke = base.stroke.with_controls(*controls);
    let n = 400;
    let mean_sin2: f64 =
        (0..n).map(|k| wing_angles(&stroke, stroke.period() * k as f64 / n as f64).alpha.sin().powi(2)).sum::<f64>()
            / n as f64;
    hawkmoth::model::model3::added_flap_inertia(base) * mean_sin2 / hawkmoth::model::model3::wing_flap_inertia(base)
}
