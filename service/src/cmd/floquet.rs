//! `hawkmoth floquet`: periodic orbits, the exact hover and Floquet exponents beside the averaged poles.

use super::prelude::*;

/// The options of `hawkmoth floquet`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: crate::support::AnyModelArgs,
    /// RK4 steps per wing beat.
    #[arg(long, default_value_t = 200)]
    pub steps_per_beat: usize,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `hawkmoth floquet`.
pub fn run(Args { model, steps_per_beat, json }: Args) -> Result<()> {
    match model.body() {
        Some(body) => crate::hover_cmds::floquet(&body, steps_per_beat, json),
        None => model3(&model.overrides(), steps_per_beat, json),
    }
}

/// `floquet --model m3`: Model 3's hover orbit and multipliers with the flap driven open loop by the hover
/// feedforward torque (the default drive), beside Model 2's exact hover (the flap on its stroke) and Model 3
/// with its inner flap loop closed.
fn model3(params: &[String], steps_per_beat: usize, json: bool) -> Result<()> {
    use hawkmoth::{
        analysis::driven::DrivenPlant,
        control::flap_loop::FlapLoop,
        flight::model3::hover3_from,
        model::model3::{Actuator, Plant3},
    };
    let params = hawkmoth::model::params::Params::with_overrides(params)?;
    let body = hawkmoth::model::dynamics::Plant::new(params, hawkmoth::model::dynamics::Model::M2)?;
    let h = hawkmoth::analysis::beatmap::hover(&body, steps_per_beat)?;
    let act = Actuator::default_for(&params)?;
    let dp = DrivenPlant::new(&params, &act, &h)?;
    let u = dp.hover_input();
    let open = hawkmoth::analysis::shooting::orbit(&dp, &[u.torque, u.alpha_m, u.alpha_0], dp.start(), steps_per_beat)?;
    let p3 = Plant3::new(params, act)?;
    let lp = FlapLoop::design_default(&p3)?;
    let inner = hover3_from(&p3, &lp, &h)?;
    let m2 = h.map.multipliers()?;
    let out = serde_json::json!({
        "model": "m3",
        "steps_per_beat": steps_per_beat,
        "actuator": act,
        "hover_controls": crate::output::ControlsOut::new(&h.controls),
        "torque_driven": {
            "state_names": hawkmoth::model::model3::STATE_SIGNALS.map(|s| s.name),
            "orbit_start": crate::output::state_json(&open.start),
            "q_ripple": open.q_ripple,
            "floquet_multipliers": crate::output::complex_json(&open.multipliers),
            "floquet_exponents": open.exponents,
        },
        "inner_loop": {"bandwidth": lp.bandwidth, "controls": crate::output::ControlsOut::new(&inner.controls), "floquet_multipliers": crate::output::complex_json(&inner.multipliers)},
        "model2_exact_hover": {"floquet_multipliers": crate::output::complex_json(&m2), "floquet_exponents": h.map.exponents()?},
    });
    if json {
        return print_json(&out);
    }
    let modulus = |v: &[(f64, f64)]| v.iter().map(|m| format!("{:.4}", m.0.hypot(m.1))).collect::<Vec<_>>().join(" ");
    let s = format!(
        "model 3 at Model 2's exact hover (alpha_m = {:.3} deg), drive J/I_w = {}, quality {}\n\
         Floquet multiplier moduli, largest first:\n\
         \x20 torque-driven flap (feedforward, open loop), 6 states: {}\n\
         \x20 inner flap loop closed (lambda = {:.0} rad/s), 8 states: {}\n\
         \x20 Model 2 (the flap on its stroke), 4 states:            {}\n",
        h.controls[1].to_degrees(),
        Actuator::DEFAULT_ROTOR_RATIO,
        Actuator::DEFAULT_QUALITY,
        modulus(&open.multipliers),
        lp.bandwidth,
        modulus(&inner.multipliers),
        modulus(&m2),
    );
    print!("{s}");
    Ok(())
}
