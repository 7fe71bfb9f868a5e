//! The SSP 1.0 systems (System Structure and Parameterization): FMI 2.0 FMUs under `resources/`, their
//! connections, their configuration as parameter bindings, a default experiment and the fixed
//! communication step that libcosim's master reads (the Open Simulation Platform annotation). Generated
//! from the variable tables, like the model descriptions.
//! - `HawkmothLoop.ssp`: the plant and the controller (body state to the controller, commands to the plant).
//! - `HawkmothGustLoop.ssp`: the same pair with the wind FMU's output on the plant's wind inputs, through a
//!   horizontal `1 − cos` gust.

use crate::variables::{Causality, ModelKind};

/// Communication step (s): a whole number of libcosim's nanoseconds.
pub const STEP: f64 = 1e-3;
/// Default experiment: a horizontal step of this size (m/s), flown for [`STOP`] seconds.
pub const W_REF: f64 = 0.3;
/// Default stop time (s).
pub const STOP: f64 = 5.0;
/// The gust loop's gust: horizontal, amplitude (m/s), start and duration (s).
pub const GUST: [f64; 3] = [0.2, 1.0, 0.5];

/// One system: its name, description, components and connections.
pub struct System {
    /// `name` of the system, and of the `.ssp` file.
    pub name: &'static str,
    description: &'static str,
    /// `(instance name, FMU)`.
    pub components: Vec<(&'static str, ModelKind)>,
    with_wind: bool,
}

/// `HawkmothLoop`: Model 2 flown by its beat-map servo through a step of `w`.
pub fn hover_loop() -> System {
    System {
        name: "HawkmothLoop",
        description: "The hawkmoth (Model 2, 47 mg wings) flown by its beat-map LQ servo: plant and controller FMUs coupled at a 1 ms communication step",
        components: vec![("plant", ModelKind::Plant), ("controller", ModelKind::Controller)],
        with_wind: false,
    }
}

/// `HawkmothGustLoop`: Model 2 holding hover under its beat-map servo through a horizontal gust.
pub fn gust_loop() -> System {
    System {
        name: "HawkmothGustLoop",
        description: "The hawkmoth (Model 2) holding hover under its beat-map LQ servo through a 0.2 m/s, 0.5 s horizontal 1 - cos gust from 1 s: wind, plant and controller FMUs coupled at a 1 ms communication step",
        components: vec![("wind", ModelKind::Wind), ("plant", ModelKind::Plant), ("controller", ModelKind::Controller)],
        with_wind: true,
    }
}

impl System {
    /// `(from component, output, to component, input)`.
    pub fn connections(&self) -> Vec<(&'static str, String, &'static str, String)> {
        let mut c: Vec<_> =
            ["u", "w", "theta", "q"].iter().map(|n| ("plant", n.to_string(), "controller", n.to_string())).collect();
        c.extend(
            ["phi_0", "alpha_m", "alpha_0"]
                .iter()
                .map(|n| ("controller", format!("cmd_d_{n}"), "plant", format!("d_{n}"))),
        );
        if self.with_wind {
            c.extend(
                ["wind_horizontal", "wind_vertical"].iter().map(|n| ("wind", n.to_string(), "plant", n.to_string())),
            );
        }
        c
    }

    /// Parameter bindings of each component: the real vehicle (Model 2) and its beat-map servo, the step
    /// command of the hover loop's experiment, the gust loop's gust.
    fn bindings(&self, component: &str) -> Vec<(&'static str, &'static str, f64)> {
        match component {
            "plant" => vec![("model", "Integer", 2.0), ("trim", "Integer", 2.0)],
            "wind" => vec![
                ("gust_horizontal_amplitude", "Real", GUST[0]),
                ("gust_horizontal_start", "Real", GUST[1]),
                ("gust_horizontal_duration", "Real", GUST[2]),
            ],
            _ => {
                let mut b = vec![("model", "Integer", 2.0), ("trim", "Integer", 2.0), ("feedback", "Integer", 3.0)];
                if !self.with_wind {
                    b.push(("w_ref", "Real", W_REF));
                }
                b
            }
        }
    }

    fn component(&self, name: &str, kind: ModelKind) -> String {
        let id = kind.identifier();
        let vars = kind.variables();
        let used: Vec<String> = self
            .connections()
            .iter()
            .flat_map(|(a, o, b, i)| [(*a == name).then(|| o.clone()), (*b == name).then(|| i.clone())])
            .flatten()
            .collect();
        let mut s = format!(
            "      <ssd:Component name=\"{name}\" type=\"application/x-fmu-sharedlibrary\" source=\"resources/{id}.fmu\">\n        <ssd:Connectors>\n"
        );
        for v in vars.iter().filter(|v| used.iter().any(|u| u == v.name)) {
            let kind = if v.causality == Causality::Output { "output" } else { "input" };
            s += &format!("          <ssd:Connector name=\"{}\" kind=\"{kind}\"><ssc:Real/></ssd:Connector>\n", v.name);
        }
        s += "        </ssd:Connectors>\n        <ssd:ParameterBindings>\n          <ssd:ParameterBinding>\n            <ssd:ParameterValues>\n";
        s += &format!(
            "              <ssv:ParameterSet version=\"1.0\" name=\"{name}\">\n                <ssv:Parameters>\n"
        );
        for (p, ty, v) in self.bindings(name) {
            s += &format!("                  <ssv:Parameter name=\"{p}\"><ssv:{ty} value=\"{v}\"/></ssv:Parameter>\n");
        }
        s += "                </ssv:Parameters>\n              </ssv:ParameterSet>\n            </ssd:ParameterValues>\n          </ssd:ParameterBinding>\n        </ssd:ParameterBindings>\n      </ssd:Component>\n";
        s
    }

    /// `SystemStructure.ssd`.
    pub fn system_structure(&self) -> String {
        let name = self.name;
        let mut s = format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<ssd:SystemStructureDescription xmlns:ssd=\"http://ssp-standard.org/SSP1/SystemStructureDescription\" xmlns:ssc=\"http://ssp-standard.org/SSP1/SystemStructureCommon\" xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\" xmlns:osp=\"http://opensimulationplatform.com/SSP/OSPAnnotations\" version=\"1.0\" name=\"{name}\">\n",
        );
        s += &format!("  <ssd:System name=\"{name}\" description=\"{}\">\n    <ssd:Elements>\n", self.description);
        for (n, kind) in &self.components {
            s += &self.component(n, *kind);
        }
        s += "    </ssd:Elements>\n    <ssd:Connections>\n";
        for (a, o, b, i) in self.connections() {
            s += &format!("      <ssd:Connection startElement=\"{a}\" startConnector=\"{o}\" endElement=\"{b}\" endConnector=\"{i}\"/>\n");
        }
        s += "    </ssd:Connections>\n    <ssd:Annotations>\n      <ssc:Annotation type=\"org.open-simulation-platform\">\n        <osp:SimulationInformation>\n";
        s += &format!("          <osp:FixedStepMaster description=\"FixedStepAlgorithm\" stepSize=\"{STEP}\"/>\n");
        s += "        </osp:SimulationInformation>\n      </ssc:Annotation>\n    </ssd:Annotations>\n  </ssd:System>\n";
        // libcosim reads its master's step from here (older versions from the system's annotation above).
        s += &format!("  <ssd:DefaultExperiment startTime=\"0.0\" stopTime=\"{STOP}\">\n    <ssd:Annotations>\n      <ssc:Annotation type=\"com.opensimulationplatform\">\n        <osp:Algorithm>\n          <osp:FixedStepAlgorithm baseStepSize=\"{STEP}\"/>\n        </osp:Algorithm>\n      </ssc:Annotation>\n    </ssd:Annotations>\n  </ssd:DefaultExperiment>\n</ssd:SystemStructureDescription>\n");
        s
    }
}
