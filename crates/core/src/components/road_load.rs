//! Road load: rolling resistance, aerodynamic drag and grade, from physical
//! coefficients or from coast-down coefficients A, B, C.

use serde::{Deserialize, Serialize};

use crate::util::check::{self, Checked};
use crate::util::units::{MPS_PER_MPH, N_PER_LBF};

/// The forces resisting motion on the flat: physical coefficients or
/// coast-down coefficients.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RoadLoad {
    /// F = crr m g cos(angle) + 1/2 rho cd A (v + headwind)^2.
    Physical {
        /// Rolling-resistance coefficient, dimensionless.
        crr: f64,
        /// Aerodynamic drag coefficient, dimensionless.
        cd: f64,
        /// Frontal area, m^2.
        frontal_area_m2: f64,
    },
    /// Coast-down coefficients in SI: F = A + B v + C v^2 on the flat (v in m/s, F in N).
    /// A is scaled by cos(angle) on a grade; the C term uses the airspeed.
    Coastdown {
        /// Constant term A, N.
        a_n: f64,
        /// Linear term B, N/(m/s).
        b_n_per_mps: f64,
        /// Quadratic term C, N/(m/s)^2.
        c_n_per_mps2: f64,
        /// The air density of the coast-down test, kg/m^3: when given, the
        /// aerodynamic term scales with the run's density over it (colder air,
        /// more drag). Absent: the coefficients are used as they are.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        test_air_density_kg_m3: Option<f64>,
    },
    /// EPA target coefficients as published: F (lbf) = A + B v + C v^2 with v in mph.
    CoastdownImperial {
        /// Constant term A, lbf.
        a_lbf: f64,
        /// Linear term B, lbf/mph.
        b_lbf_per_mph: f64,
        /// Quadratic term C, lbf/mph^2.
        c_lbf_per_mph2: f64,
        /// As for `coastdown`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        test_air_density_kg_m3: Option<f64>,
    },
}

/// The road load reduced to three SI coefficients, computed once per run:
/// F = (f0 cos(angle) + f1 v) + f2 (v + w)|v + w| (+ m g sin(angle), handled by the engine).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadLoadCoefficients {
    /// Constant (rolling) force on the flat, N.
    pub f0_n: f64,
    /// Linear term, N/(m/s).
    pub f1_n_per_mps: f64,
    /// Quadratic (aerodynamic) term on airspeed, N/(m/s)^2.
    pub f2_n_per_mps2: f64,
}

impl RoadLoadCoefficients {
    /// Rolling resistance (with the linear term) at speed `v` on a slope
    /// of cosine `cos`, N: the engines' and the bench's one formula.
    #[inline]
    pub fn rolling_n(&self, v: f64, cos: f64) -> f64 {
        self.f0_n * cos + self.f1_n_per_mps * v
    }

    /// Aerodynamic drag at airspeed `air` (road speed plus headwind), N,
    /// signed with the airspeed (a tailwind faster than the vehicle pushes).
    #[inline]
    pub fn aero_n(&self, air: f64) -> f64 {
        self.f2_n_per_mps2 * air * air.abs()
    }
}

/// The cosine and sine of a slope of `grade` (rise over run).
#[inline]
pub fn slope_of(grade: f64) -> (f64, f64) {
    let cos = 1.0 / (1.0 + grade * grade).sqrt();
    (cos, grade * cos)
}

impl RoadLoad {
    /// The coefficients in SI for a vehicle of `mass_kg` in air of
    /// `air_density` kg/m^3.
    pub fn coefficients(&self, mass_kg: f64, air_density: f64) -> RoadLoadCoefficients {
        match *self {
            RoadLoad::Physical {
                crr,
                cd,
                frontal_area_m2,
            } => RoadLoadCoefficients {
                f0_n: crr * mass_kg * crate::util::units::G,
                f1_n_per_mps: 0.0,
                f2_n_per_mps2: 0.5 * air_density * cd * frontal_area_m2,
            },
            RoadLoad::Coastdown {
                a_n,
                b_n_per_mps,
                c_n_per_mps2,
                test_air_density_kg_m3,
            } => RoadLoadCoefficients {
                f0_n: a_n,
                f1_n_per_mps: b_n_per_mps,
                f2_n_per_mps2: c_n_per_mps2 * density_ratio(air_density, test_air_density_kg_m3),
            },
            RoadLoad::CoastdownImperial {
                a_lbf,
                b_lbf_per_mph,
                c_lbf_per_mph2,
                test_air_density_kg_m3,
            } => RoadLoadCoefficients {
                f0_n: a_lbf * N_PER_LBF,
                f1_n_per_mps: b_lbf_per_mph * N_PER_LBF / MPS_PER_MPH,
                f2_n_per_mps2: c_lbf_per_mph2 * N_PER_LBF / (MPS_PER_MPH * MPS_PER_MPH)
                    * density_ratio(air_density, test_air_density_kg_m3),
            },
        }
    }

    /// Every coefficient in its allowed range.
    pub fn validate(&self) -> Checked {
        match *self {
            RoadLoad::Physical {
                crr,
                cd,
                frontal_area_m2,
            } => {
                check::in_range("crr", crr, 0.0, 0.1)?;
                check::in_range("cd", cd, 0.0, 2.0)?;
                check::in_range("frontal_area_m2", frontal_area_m2, 0.0, 20.0)
            }
            RoadLoad::Coastdown {
                a_n,
                b_n_per_mps,
                c_n_per_mps2,
                test_air_density_kg_m3,
            } => {
                check::in_range("a_n", a_n, 0.0, 10_000.0)?;
                check::in_range("b_n_per_mps", b_n_per_mps, -500.0, 500.0)?;
                check::in_range("c_n_per_mps2", c_n_per_mps2, 0.0, 50.0)?;
                check_test_density(test_air_density_kg_m3)
            }
            RoadLoad::CoastdownImperial {
                a_lbf,
                b_lbf_per_mph,
                c_lbf_per_mph2,
                test_air_density_kg_m3,
            } => {
                check::in_range("a_lbf", a_lbf, 0.0, 2_000.0)?;
                check::in_range("b_lbf_per_mph", b_lbf_per_mph, -50.0, 50.0)?;
                check::in_range("c_lbf_per_mph2", c_lbf_per_mph2, 0.0, 2.0)?;
                check_test_density(test_air_density_kg_m3)
            }
        }
    }
}

/// The run's air density over the coast-down test's (1 when the test's is not given).
fn density_ratio(air_density: f64, test: Option<f64>) -> f64 {
    test.map_or(1.0, |t| air_density / t)
}

fn check_test_density(test: Option<f64>) -> Checked {
    match test {
        Some(rho) => check::in_range("test_air_density_kg_m3", rho, 0.3, 2.0),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn imperial_coastdown_converts_to_si() {
        let rl = RoadLoad::CoastdownImperial {
            a_lbf: 27.02,
            b_lbf_per_mph: 0.2873,
            c_lbf_per_mph2: 0.0122,
            test_air_density_kg_m3: None,
        };
        let c = rl.coefficients(0.0, 1.2);
        // At 50 mph: 27.02 + 14.365 + 30.5 = 71.885 lbf.
        let v = 50.0 * MPS_PER_MPH;
        let f = c.f0_n + c.f1_n_per_mps * v + c.f2_n_per_mps2 * v * v;
        assert!((f - 71.885 * N_PER_LBF).abs() < 1e-9);
    }

    #[test]
    fn a_coastdown_with_its_test_density_scales_the_aero_term_only() {
        let rl = RoadLoad::Coastdown {
            a_n: 120.0,
            b_n_per_mps: 1.0,
            c_n_per_mps2: 0.4,
            test_air_density_kg_m3: Some(1.2),
        };
        // Air 10 % denser than at the test: C 10 % larger, A and B as given.
        let c = rl.coefficients(1500.0, 1.32);
        assert_eq!((c.f0_n, c.f1_n_per_mps), (120.0, 1.0));
        assert!((c.f2_n_per_mps2 - 0.44).abs() < 1e-12);
        rl.validate().unwrap();
    }
}
