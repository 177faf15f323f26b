//! Parameter spaces: which case fields a study varies, over which range, with which law.
//!
//! A parameter is a dotted case path (`rail.span_length`, `pantograph.masses[0]`), so anything a
//! case file holds can be studied. Bounds are nominal ± percent or explicit; the law maps the
//! unit interval of the samplers onto the bounds.

use super::StudyError;
use crate::case::{number, Case, CaseError, CaseTree};
use serde::{Deserialize, Serialize};

/// How a parameter is distributed between its bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Distribution {
    /// Uniform on `[lower, upper]`.
    Uniform,
    /// Normal with mean at the middle of the bounds and σ = (upper − lower)/4, truncated to the
    /// bounds (so 95 % of the untruncated mass lies inside them).
    Normal,
    /// `ln x` uniform on `[ln lower, ln upper]` (bounds > 0): for quantities spanning decades.
    LogUniform,
}

/// One varied case field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    /// Short label for tables and plots (`Lsp`, `EI`, `m1`).
    pub name: String,
    /// Dotted case path.
    pub path: String,
    /// Value in the case [the field's SI unit].
    pub nominal: f64,
    /// Lower bound [same unit].
    pub lower: f64,
    /// Upper bound [same unit].
    pub upper: f64,
    /// Law between the bounds.
    pub distribution: Distribution,
}

impl Parameter {
    /// The value at quantile `u ∈ [0, 1]`.
    pub fn at_quantile(&self, u: f64) -> f64 {
        let (a, b) = (self.lower, self.upper);
        match self.distribution {
            Distribution::Uniform => a + u * (b - a),
            Distribution::LogUniform => (a.ln() + u * (b.ln() - a.ln())).exp(),
            Distribution::Normal => {
                // Truncated to ±2σ: u ↦ Φ⁻¹(Φ(−2) + u (Φ(2) − Φ(−2))).
                let (lo, hi) = (normal_cdf(-2.0), normal_cdf(2.0));
                let z = super::sensitivity::norm_ppf(lo + u * (hi - lo));
                0.5 * (a + b) + z * (b - a) / 4.0
            }
        }
    }

    /// Change from nominal [%].
    pub fn change_pct(&self, value: f64) -> f64 {
        100.0 * (value / self.nominal - 1.0)
    }
}

/// Standard normal CDF, `Φ(x) = erfc(−x/√2)/2`, with erfc from W. J. Cody's rational
/// Chebyshev approximation as given by Numerical Recipes (`erfcc`, relative error < 1.2e-7),
/// ample for mapping quantiles.
fn normal_cdf(x: f64) -> f64 {
    let z = -x / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.5 * z.abs());
    let poly = -z * z - 1.26551223
        + t * (1.00002368
            + t * (0.37409196
                + t * (0.09678418
                    + t * (-0.18628806
                        + t * (0.27886807
                            + t * (-1.13520398
                                + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277))))))));
    let erfc = t * poly.exp();
    0.5 * if z >= 0.0 { erfc } else { 2.0 - erfc }
}

/// An ordered set of parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Space {
    /// The parameters, in the order of the sample columns.
    pub parameters: Vec<Parameter>,
}

/// The paper's 13 variables (Section 4), each uniform on ±20 % of its value in `tree`.
pub const PAPER13: [(&str, &str); 13] = [
    ("Lsp", "line.span_length"),
    ("EA", "rail.axial_stiffness"),
    ("EI", "rail.bending_stiffness"),
    ("rhoA", "rail.mass_per_length"),
    ("m1", "pantograph.masses[0]"),
    ("m2", "pantograph.masses[1]"),
    ("m3", "pantograph.masses[2]"),
    ("c1", "pantograph.dampings[0]"),
    ("c2", "pantograph.dampings[1]"),
    ("c3", "pantograph.dampings[2]"),
    ("k1", "pantograph.stiffnesses[0]"),
    ("k2", "pantograph.stiffnesses[1]"),
    ("k3", "pantograph.stiffnesses[2]"),
];

/// The paper's 5 optimisation variables (Section 5).
pub const PAPER5: [(&str, &str); 5] = [
    ("Lsp", "line.span_length"),
    ("EI", "rail.bending_stiffness"),
    ("rhoA", "rail.mass_per_length"),
    ("m1", "pantograph.masses[0]"),
    ("m2", "pantograph.masses[1]"),
];

/// One entry of a space file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ParameterFile {
    path: String,
    name: Option<String>,
    range_pct: Option<f64>,
    lower: Option<f64>,
    upper: Option<f64>,
    #[serde(default = "uniform")]
    distribution: Distribution,
}

fn uniform() -> Distribution {
    Distribution::Uniform
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpaceFile {
    parameter: Vec<ParameterFile>,
}

fn bad(parameter: &str, value: impl ToString, allowed: &str) -> StudyError {
    StudyError::Parameter {
        parameter: parameter.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

impl Space {
    /// Each `(name, path)` on nominal ± `range_pct` %, uniform.
    pub fn around(
        tree: &CaseTree,
        names_and_paths: &[(&str, &str)],
        range_pct: f64,
    ) -> Result<Space, StudyError> {
        let parameters = names_and_paths
            .iter()
            .map(|(name, path)| ParameterFile {
                path: path.to_string(),
                name: Some(name.to_string()),
                range_pct: Some(range_pct),
                lower: None,
                upper: None,
                distribution: Distribution::Uniform,
            })
            .collect();
        Self::build(
            tree,
            SpaceFile {
                parameter: parameters,
            },
        )
    }

    /// A built-in space by name: `paper13` or `paper5`.
    pub fn builtin(name: &str, tree: &CaseTree) -> Result<Space, StudyError> {
        match name {
            "paper13" => Self::around(tree, &PAPER13, 20.0),
            "paper5" => Self::around(tree, &PAPER5, 20.0),
            other => Err(bad(
                "--space",
                other,
                "paper13, paper5, or a space TOML file",
            )),
        }
    }

    /// A space from TOML: `[[parameter]]` tables with `path`, optional `name`, and either
    /// `range_pct` or `lower` + `upper`, and `distribution` (default `uniform`).
    pub fn from_toml(text: &str, source_name: &str, tree: &CaseTree) -> Result<Space, StudyError> {
        let file: SpaceFile = toml::from_str(text).map_err(|e| StudyError::SpaceFile {
            source_name: source_name.to_string(),
            message: e.to_string().trim().to_string(),
        })?;
        Self::build(tree, file)
    }

    fn build(tree: &CaseTree, file: SpaceFile) -> Result<Space, StudyError> {
        if file.parameter.is_empty() {
            return Err(bad("parameter", "[]", "at least one parameter"));
        }
        let mut parameters = Vec::new();
        for p in file.parameter {
            crate::case::check_path(&p.path)?;
            let nominal = tree.get_f64(&p.path).ok_or_else(|| {
                bad(&p.path, "(not found)", "a numeric key of the case, e.g. rail.bending_stiffness or pantograph.masses[0]")
            })?;
            if matches!(tree.get(&p.path), Some(toml::Value::Integer(_))) {
                return Err(bad(
                    &p.path,
                    number(nominal),
                    "a continuous field: this one is an integer (a count, an index or an order), \
which a sampled value between two bounds cannot set",
                ));
            }
            if p.path.starts_with("simulation.speeds_kmh") {
                return Err(bad(
                    &p.path,
                    number(nominal),
                    "a field that changes the simulation at a given speed: the speeds of a study \
are its list of speeds, each run uses one of them",
                ));
            }
            let (lower, upper) = match (p.range_pct, p.lower, p.upper) {
                (Some(pct), None, None) => {
                    if !(pct.is_finite() && pct > 0.0 && pct < 100.0) {
                        return Err(bad(
                            &p.path,
                            format!("range_pct = {}", number(pct)),
                            "a percentage in (0, 100)",
                        ));
                    }
                    let (a, b) = (nominal * (1.0 - pct / 100.0), nominal * (1.0 + pct / 100.0));
                    (a.min(b), a.max(b))
                }
                (None, Some(a), Some(b)) => (a, b),
                _ => {
                    return Err(bad(
                        &p.path,
                        "bounds",
                        "either range_pct, or lower and upper",
                    ))
                }
            };
            if !(lower.is_finite() && upper.is_finite() && lower < upper) {
                return Err(bad(
                    &p.path,
                    format!("[{}, {}]", number(lower), number(upper)),
                    "finite bounds with lower < upper",
                ));
            }
            if p.distribution == Distribution::LogUniform && lower <= 0.0 {
                return Err(bad(
                    &p.path,
                    number(lower),
                    "lower > 0 for a log-uniform parameter",
                ));
            }
            if parameters.iter().any(|q: &Parameter| q.path == p.path) {
                return Err(bad(&p.path, "twice", "each path once"));
            }
            // Names label the outputs' rows and columns (the CLI audit of session 14: two
            // parameters named `m` gave two groups of rows no reader could tell apart).
            let name = p.name.unwrap_or_else(|| p.path.clone());
            if name.trim().is_empty() {
                return Err(bad(
                    &p.path,
                    format!("name = {name:?}"),
                    "a name that is not empty",
                ));
            }
            if let Some(q) = parameters.iter().find(|q: &&Parameter| q.name == name) {
                return Err(bad(
                    &p.path,
                    format!("name = {name:?}"),
                    &format!(
                        "a name of its own: `{}` has it (names label the outputs)",
                        q.path
                    ),
                ));
            }
            let parameter = Parameter {
                name,
                path: p.path,
                nominal,
                lower,
                upper,
                distribution: p.distribution,
            };
            // Both ends must give a valid case (e.g. a mass stays positive), and different
            // simulations (e.g. a rod property does nothing with explicit supports).
            let mut ends = Vec::with_capacity(2);
            for v in [lower, upper] {
                let mut t = tree.clone();
                let case = t
                    .set_path(&parameter.path, toml::Value::Float(v))
                    .and_then(|_| t.build())
                    .map_err(|e| match tree.build() {
                        // Invalid whatever the parameter (a profile that cannot be read):
                        // the case's error, not this bound's.
                        Err(e) => StudyError::Case(e),
                        Ok(_) => bad(
                            &parameter.path,
                            number(v),
                            &format!("a value giving a valid case: {e}"),
                        ),
                    })?;
                ends.push(case);
            }
            if ends[0].same_simulation(&ends[1]) {
                return Err(bad(
                    &parameter.path,
                    format!("[{}, {}]", number(lower), number(upper)),
                    "a field that changes the simulation: the case at the lower and at the upper \
bound is the same (is the field unused with the case's other settings?)",
                ));
            }
            parameters.push(parameter);
        }
        Ok(Space { parameters })
    }

    /// Number of parameters.
    pub fn dimension(&self) -> usize {
        self.parameters.len()
    }

    /// Physical values of a unit-cube point.
    pub fn values(&self, unit: &[f64]) -> Vec<f64> {
        self.parameters
            .iter()
            .zip(unit)
            .map(|(p, &u)| p.at_quantile(u))
            .collect()
    }

    /// The case with the parameters set to `values`.
    pub fn case(&self, tree: &CaseTree, values: &[f64]) -> Result<Case, CaseError> {
        let mut t = tree.clone();
        for (p, &v) in self.parameters.iter().zip(values) {
            t.set_path(&p.path, toml::Value::Float(v))?;
        }
        t.build()
    }

    /// Parameter labels.
    pub fn names(&self) -> Vec<String> {
        self.parameters.iter().map(|p| p.name.clone()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper13_space_spans_plus_minus_20_percent() {
        let s = Space::builtin("paper13", &CaseTree::reference()).unwrap();
        assert_eq!(s.dimension(), 13);
        let lsp = &s.parameters[0];
        assert_eq!((lsp.lower, lsp.upper), (6.4, 9.6));
        assert_eq!(lsp.at_quantile(0.5), 8.0);
        let case = s
            .case(&CaseTree::reference(), &s.values(&[1.0; 13]))
            .unwrap();
        assert!((case.line.span_length - 9.6).abs() < 1e-12);
        assert!((case.pantograph.masses[0] - 1.2 * 10.31).abs() < 1e-12);
        assert_eq!(case.evaluation_window(), (10.0 * 9.6, 20.0 * 9.6));
    }

    #[test]
    fn laws_map_the_unit_interval_onto_the_bounds() {
        let mut p = Space::builtin("paper5", &CaseTree::reference())
            .unwrap()
            .parameters[1]
            .clone();
        for d in [
            Distribution::Uniform,
            Distribution::LogUniform,
            Distribution::Normal,
        ] {
            p.distribution = d;
            assert!(
                (p.at_quantile(0.0) - p.lower).abs() < 1e-6 * p.lower,
                "{d:?}"
            );
            assert!(
                (p.at_quantile(1.0) - p.upper).abs() < 1e-6 * p.upper,
                "{d:?}"
            );
            assert!(p.at_quantile(0.3) < p.at_quantile(0.7));
        }
        p.distribution = Distribution::Normal;
        assert!((p.at_quantile(0.5) - p.nominal).abs() < 1e-9 * p.nominal);
        assert!((normal_cdf(1.0) - 0.841344746).abs() < 2e-7);
    }

    #[test]
    fn bad_spaces_are_rejected_by_parameter() {
        let t = CaseTree::reference();
        let err = |text: &str| {
            Space::from_toml(text, "s.toml", &t)
                .unwrap_err()
                .to_string()
        };
        assert!(
            err("[[parameter]]\npath = \"rail.stiffness\"\nrange_pct = 10\n")
                .contains("rail.stiffness")
        );
        assert!(
            err("[[parameter]]\npath = \"rail.mass_per_length\"\nlower = 9.0\nupper = 8.0\n")
                .contains("lower < upper")
        );
        assert!(
            err("[[parameter]]\npath = \"pantograph.masses[0]\"\nrange_pct = 100\n")
                .contains("(0, 100)")
        );
        assert!(
            err("[[parameter]]\npath = \"pantograph.masses[0]\"\nlower = -1.0\nupper = 8.0\n")
                .contains("valid case")
        );
        assert!(
            err("[[parameter]]\npath = \"rail.mass_per_length\"\nrange = 3\n")
                .contains("unknown field")
        );
        assert!(err("parameter = []\n").contains("at least one"));
        // The CLI audit of session 14: one field under two spellings, two parameters of one
        // name, an empty name.
        let m = |path: &str, name: &str| {
            format!("[[parameter]]\npath = \"{path}\"\nname = \"{name}\"\nrange_pct = 10\n")
        };
        let msg = err(&(m("pantograph.masses[0]", "a") + &m("pantograph.masses[00]", "b")));
        assert!(msg.contains("`[00]` is not an index"), "{msg}");
        let msg = err(&(m("pantograph.masses[0]", "m") + &m("pantograph.masses[1]", "m")));
        assert_eq!(
            msg,
            "parameter `pantograph.masses[1]` = name = \"m\": must be a name of its own: \
`pantograph.masses[0]` has it (names label the outputs)"
        );
        let msg = err(&m("pantograph.masses[0]", " "));
        assert!(msg.contains("a name that is not empty"), "{msg}");
        // Absurd numbers in exponent form, not their 301 digits.
        let msg = err("[[parameter]]\npath = \"rail.mass_per_length\"\nrange_pct = 1e300\n");
        assert!(
            msg.contains("range_pct = 1e300") && msg.len() < 200,
            "{msg}"
        );
        let msg =
            err("[[parameter]]\npath = \"rail.mass_per_length\"\nlower = 1e300\nupper = 1e-300\n");
        assert!(msg.contains("[1e300, 1e-300]"), "{msg}");
    }

    #[test]
    fn r10_8_integer_fields_are_refused_as_parameters() {
        let t = CaseTree::reference();
        for path in [
            "line.n_spans",
            "line.elements_per_span",
            "evaluation.last_span",
            "evaluation.first_span",
            "evaluation.filter_order",
        ] {
            let text = format!("[[parameter]]\npath = \"{path}\"\nrange_pct = 10\n");
            let e = Space::from_toml(&text, "s.toml", &t)
                .unwrap_err()
                .to_string();
            assert!(e.contains(path) && e.contains("integer"), "{path}: {e}");
        }
    }

    #[test]
    fn r10_9_speed_and_ineffective_paths_are_refused_as_parameters() {
        let t = CaseTree::reference();
        let e = Space::from_toml(
            "[[parameter]]\npath = \"simulation.speeds_kmh[0]\"\nrange_pct = 10\n",
            "s.toml",
            &t,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("simulation.speeds_kmh[0]") && e.contains("speeds"),
            "{e}"
        );
        // A rod property with explicit supports changes nothing.
        let mut t = CaseTree::reference();
        for s in [
            "supports.model=explicit",
            "supports.stiffness=1e5",
            "supports.mass=1",
        ] {
            t.set_assignment(s).unwrap();
        }
        let e = Space::from_toml(
            "[[parameter]]\npath = \"supports.radius\"\nrange_pct = 10\n",
            "s.toml",
            &t,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("supports.radius") && e.contains("is the same"),
            "{e}"
        );
        // The README's space example stays valid.
        Space::from_toml(
            "[[parameter]]\npath = \"supports.damping\"\nlower = 0.0\nupper = 50.0\n",
            "s.toml",
            &CaseTree::reference(),
        )
        .unwrap();
    }
}
