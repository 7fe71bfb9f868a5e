//! `hawkmoth sweep`: Trade studies of section 4.3 (Tables 4.6, 4.7).

use super::prelude::*;

/// The trade studies of `sweep`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Study {
    /// Table 4.6: the hinge offset `l1` from 1 to 0 of nominal.
    HingeOffset,
    /// Table 4.7: the body pitch inertia from 1e-7 to 1e-4 kg m².
    BodyInertia,
}

fn study_name(s: Study) -> &'static str {
    match s {
        Study::HingeOffset => "hinge-offset",
        Study::BodyInertia => "body-inertia",
    }
}

/// The options of `hawkmoth sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// hinge-offset (l1 from 1 to 0 of nominal) or body-inertia (1e-7 … 1e-4 kg m²).
    #[arg(value_enum)]
    pub study: Study,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `hawkmoth sweep`.
pub fn run(Args { model, study, json }: Args) -> Result<()> {
    let p = plant(&model)?;
    let nodes = hawkmoth::analysis::averaging::DEFAULT_NODES;
    let points = match study {
        Study::HingeOffset => studies::hinge_offset_sweep(*p.params(), p.model(), nodes)?,
        Study::BodyInertia => studies::body_inertia_sweep(*p.params(), p.model(), nodes)?,
    };
    if json {
        print_json(&output::SweepOut::new(p.model(), study_name(study), &points))
    } else {
        emit(&output::SweepOut::new(p.model(), study_name(study), &points).text())
    }
}
