//! Quasi-static electric machine: a torque-speed envelope for motoring and
//! generating, and losses from an efficiency map, a loss polynomial or a
//! constant efficiency; plus the inverter efficiency.

use serde::{Deserialize, Serialize};

use crate::util::check::{self, Checked, ParamError};
use crate::util::interp::{bilinear, strictly_increasing};
use crate::util::units::{serde_kw, serde_kw_opt, serde_rpm, serde_rpm_vec};

/// The quasi-static traction motor: its torque and power envelope, its
/// inverter and its losses (`[vehicle.motor]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorParams {
    /// Peak torque while motoring, N m.
    pub peak_torque_nm: f64,
    /// Peak mechanical power while motoring (file: kW).
    #[serde(rename = "peak_power_kw", with = "serde_kw")]
    pub peak_power_w: f64,
    /// Highest shaft speed (file: rpm); no torque above it.
    #[serde(rename = "max_speed_rpm", with = "serde_rpm")]
    pub max_speed_rad_s: f64,
    /// Peak braking torque while generating, N m. Default: the motoring peak.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub regen_peak_torque_nm: Option<f64>,
    /// Peak mechanical power while generating (file: kW). Default: the motoring peak.
    #[serde(
        rename = "regen_peak_power_kw",
        with = "serde_kw_opt",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub regen_peak_power_w: Option<f64>,
    /// Rotor inertia, kg m^2 (counts in the vehicle's rotating mass). Default 0.
    #[serde(default)]
    pub inertia_kg_m2: f64,
    /// DC-to-AC efficiency of the inverter or chopper, both directions.
    pub inverter_efficiency: f64,
    /// How its losses are described.
    pub losses: MotorLosses,
}

/// How the machine's losses are described.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum MotorLosses {
    /// Efficiency over speed x torque, bilinear, edge values held outside the grid.
    /// With a torque axis of non-negative values the map serves generating as well (by |T|).
    EfficiencyMap {
        /// The speed axis (file: rpm), increasing.
        #[serde(rename = "speed_rpm", with = "serde_rpm_vec")]
        speed_rad_s: Vec<f64>,
        /// The torque axis, N m, increasing.
        torque_nm: Vec<f64>,
        /// One row per torque breakpoint, one column per speed breakpoint.
        efficiency: Vec<Vec<f64>>,
    },
    /// Loss power over speed x torque, bilinear, edge values held outside the
    /// grid: unlike an efficiency map it holds the losses at zero torque (a
    /// machine's drag while it turns), so `tractive motor map` writes this
    /// form from a physical machine. A torque axis of non-negative values
    /// serves generating as well (by |T|); a signed one covers both.
    LossMap {
        /// The speed axis (file: rpm), increasing.
        #[serde(rename = "speed_rpm", with = "serde_rpm_vec")]
        speed_rad_s: Vec<f64>,
        /// The torque axis, N m, increasing.
        torque_nm: Vec<f64>,
        /// One row per torque breakpoint, one column per speed breakpoint, W.
        loss_w: Vec<Vec<f64>>,
    },
    /// P_loss = kc T^2 + ki |w| + kw |w|^3 + c (seed 002 eq. 13), with c only
    /// while the machine turns or carries torque.
    Polynomial {
        /// Copper-loss coefficient kc, W/(N m)^2.
        kc_w_per_nm2: f64,
        /// Iron-loss coefficient ki, W/(rad/s).
        ki_w_per_rad_s: f64,
        /// Windage coefficient kw, W/(rad/s)^3.
        kw_w_per_rad3_s3: f64,
        /// Constant loss c (inverter and controller), W.
        c_w: f64,
    },
    /// One efficiency everywhere.
    ConstantEfficiency {
        /// Shaft power over electrical power motoring, and the reverse generating.
        efficiency: f64,
    },
    /// Efficiency as a function of the shaft power's share of a reference
    /// power, |T w| / P_ref, held beyond the points, the same curve motoring
    /// and generating: NREL FASTSim's electric machine (`eff_interp_achieved`
    /// over `pwr_out_max`).
    PowerFractionEfficiency {
        /// The reference power (file: kW); FASTSim's `pwr_out_max`.
        #[serde(rename = "reference_power_kw", with = "crate::util::units::serde_kw")]
        reference_power_w: f64,
        /// Shares of the reference power, increasing.
        power_fraction: Vec<f64>,
        /// The efficiency at each share.
        efficiency: Vec<f64>,
        /// Between the points: linear (default) or a step.
        #[serde(default, skip_serializing_if = "Interpolation::is_linear")]
        interpolation: Interpolation,
        /// One efficiency for all generating instead of the curve. FASTSim
        /// 3.1.0 reads its curve at the signed power fraction, so generating
        /// it takes the curve's first value; an import sets that here.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        generating_efficiency: Option<f64>,
    },
}

/// How a one-variable table is read between its points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// A straight line between neighbouring points.
    #[default]
    Linear,
    /// Each value holds from its point up to the next (FASTSim's `Step: Lower`).
    Step,
}

impl Interpolation {
    fn is_linear(&self) -> bool {
        *self == Interpolation::Linear
    }

    /// `ys` at `x` over the breakpoints `xs`, edge values held outside.
    #[inline]
    pub fn at(self, xs: &[f64], ys: &[f64], x: f64) -> f64 {
        match self {
            Interpolation::Linear => crate::util::interp::lerp_table(xs, ys, x),
            Interpolation::Step => crate::util::interp::step_table(xs, ys, x),
        }
    }
}

impl MotorLosses {
    /// Electrical minus mechanical power, W (>= 0), at torque `t` (N m) and speed `w` (rad/s).
    #[inline(always)]
    pub fn loss(&self, t: f64, w: f64) -> f64 {
        self.loss_with_copper(t, w, 1.0)
    }

    /// [`MotorLosses::loss`] with the copper's resistance scaled by
    /// `copper` (its temperature factor): the loss polynomial's kc T^2 term.
    /// Maps and constant efficiencies carry no resistance and are unchanged.
    #[inline(always)]
    pub fn loss_with_copper(&self, t: f64, w: f64, copper: f64) -> f64 {
        let p_mech = t * w;
        match self {
            MotorLosses::EfficiencyMap {
                speed_rad_s,
                torque_nm,
                efficiency,
            } => {
                let t_key = if torque_nm[0] >= 0.0 { t.abs() } else { t };
                let eta = bilinear(speed_rad_s, torque_nm, efficiency, w.abs(), t_key);
                loss_from_efficiency(p_mech, eta)
            }
            MotorLosses::LossMap {
                speed_rad_s,
                torque_nm,
                loss_w,
            } => {
                let t_key = if torque_nm[0] >= 0.0 { t.abs() } else { t };
                bilinear(speed_rad_s, torque_nm, loss_w, w.abs(), t_key)
            }
            MotorLosses::Polynomial {
                kc_w_per_nm2,
                ki_w_per_rad_s,
                kw_w_per_rad3_s3,
                c_w,
            } => {
                if t == 0.0 && w == 0.0 {
                    0.0
                } else {
                    let wa = w.abs();
                    kc_w_per_nm2 * copper * t * t
                        + ki_w_per_rad_s * wa
                        + kw_w_per_rad3_s3 * wa * wa * wa
                        + c_w
                }
            }
            MotorLosses::ConstantEfficiency { efficiency } => {
                loss_from_efficiency(p_mech, *efficiency)
            }
            MotorLosses::PowerFractionEfficiency {
                reference_power_w,
                power_fraction,
                efficiency,
                interpolation,
                generating_efficiency,
            } => {
                let eta = match generating_efficiency {
                    Some(eta) if p_mech < 0.0 => *eta,
                    _ => interpolation.at(
                        power_fraction,
                        efficiency,
                        p_mech.abs() / reference_power_w,
                    ),
                };
                loss_from_efficiency(p_mech, eta)
            }
        }
    }

    /// The loss model's values in their allowed ranges.
    pub fn validate(&self) -> Checked {
        match self {
            MotorLosses::EfficiencyMap {
                speed_rad_s,
                torque_nm,
                efficiency,
            } => check_map(
                speed_rad_s,
                torque_nm,
                efficiency,
                "efficiency",
                |field, row| {
                    for (j, &e) in row.iter().enumerate() {
                        check::efficiency(&format!("{field}[{j}]"), e)?;
                    }
                    Ok(())
                },
            ),
            MotorLosses::LossMap {
                speed_rad_s,
                torque_nm,
                loss_w,
            } => check_map(speed_rad_s, torque_nm, loss_w, "loss_w", |field, row| {
                check::all_in_range(field, row, 0.0, 1e7)
            }),
            MotorLosses::Polynomial {
                kc_w_per_nm2,
                ki_w_per_rad_s,
                kw_w_per_rad3_s3,
                c_w,
            } => {
                check::in_range("kc_w_per_nm2", *kc_w_per_nm2, 0.0, 100.0)?;
                check::in_range("ki_w_per_rad_s", *ki_w_per_rad_s, 0.0, 1000.0)?;
                check::in_range("kw_w_per_rad3_s3", *kw_w_per_rad3_s3, 0.0, 1.0)?;
                check::in_range("c_w", *c_w, 0.0, 100_000.0)
            }
            MotorLosses::ConstantEfficiency { efficiency } => {
                check::efficiency("efficiency", *efficiency)
            }
            MotorLosses::PowerFractionEfficiency {
                reference_power_w,
                power_fraction,
                efficiency,
                generating_efficiency,
                ..
            } => {
                if let Some(eta) = generating_efficiency {
                    check::efficiency("generating_efficiency", *eta)?;
                }
                check::positive("reference_power_kw", reference_power_w / 1e3)?;
                check::breakpoints("power_fraction", power_fraction, 1)?;
                check::all_in_range("power_fraction", power_fraction, 0.0, 10.0)?;
                check::same_len(
                    "efficiency",
                    efficiency.len(),
                    power_fraction.len(),
                    "power_fraction",
                )?;
                check::all_efficiencies("efficiency", efficiency)
            }
        }
    }
}

/// Losses from an efficiency: P_mech (1/eta - 1) motoring, |P_mech| (1 - eta) generating.
#[inline]
/// A map's axes and its grid (`key`, one row per torque, one column per
/// speed), each row's values checked by `cells(field, row)`.
fn check_map(
    speed_rad_s: &[f64],
    torque_nm: &[f64],
    rows: &[Vec<f64>],
    key: &str,
    cells: impl Fn(&str, &[f64]) -> Checked,
) -> Checked {
    if !strictly_increasing(speed_rad_s, 2) {
        return Err(ParamError::new(
            "speed_rpm",
            "must hold at least 2 finite speeds in strictly increasing order",
        ));
    }
    check::breakpoints("torque_nm", torque_nm, 2)?;
    check::same_len(
        key,
        rows.len(),
        torque_nm.len(),
        "torque_nm (one row per torque)",
    )?;
    for (i, row) in rows.iter().enumerate() {
        let field = format!("{key}[{i}]");
        check::same_len(
            &field,
            row.len(),
            speed_rad_s.len(),
            "speed_rpm (one column per speed)",
        )?;
        cells(&field, row)?;
    }
    Ok(())
}

fn loss_from_efficiency(p_mech: f64, eta: f64) -> f64 {
    if p_mech >= 0.0 {
        p_mech * (1.0 / eta - 1.0)
    } else {
        -p_mech * (1.0 - eta)
    }
}

impl MotorParams {
    /// The machine scaled by `k` in active length at the same diameter,
    /// winding and current density (the usual first-order sizing law):
    /// torque, power and rotor inertia grow with the active volume (x k), the
    /// speed limit stays; at the same speed and per-unit torque (T / k) the
    /// copper and iron losses grow with the volume too (x k), so an
    /// efficiency map keeps its efficiencies on a torque axis x k, a loss map
    /// scales both axes' losses by k, and the polynomial's coefficients
    /// become kc / k, ki k, kw k and c k (the inverter's constant loss with
    /// its rating). A FASTSim curve is read at the power's share of the
    /// scaled reference. End-winding and bearing losses, which do not scale
    /// with length, are not separated: the law is a first-order one.
    pub fn scaled(&self, k: f64) -> MotorParams {
        let by_k = |v: &[f64]| v.iter().map(|x| x * k).collect::<Vec<_>>();
        let losses = match &self.losses {
            MotorLosses::EfficiencyMap {
                speed_rad_s,
                torque_nm,
                efficiency,
            } => MotorLosses::EfficiencyMap {
                speed_rad_s: speed_rad_s.clone(),
                torque_nm: by_k(torque_nm),
                efficiency: efficiency.clone(),
            },
            MotorLosses::LossMap {
                speed_rad_s,
                torque_nm,
                loss_w,
            } => MotorLosses::LossMap {
                speed_rad_s: speed_rad_s.clone(),
                torque_nm: by_k(torque_nm),
                loss_w: loss_w.iter().map(|row| by_k(row)).collect(),
            },
            MotorLosses::Polynomial {
                kc_w_per_nm2,
                ki_w_per_rad_s,
                kw_w_per_rad3_s3,
                c_w,
            } => MotorLosses::Polynomial {
                kc_w_per_nm2: kc_w_per_nm2 / k,
                ki_w_per_rad_s: ki_w_per_rad_s * k,
                kw_w_per_rad3_s3: kw_w_per_rad3_s3 * k,
                c_w: c_w * k,
            },
            MotorLosses::ConstantEfficiency { efficiency } => MotorLosses::ConstantEfficiency {
                efficiency: *efficiency,
            },
            MotorLosses::PowerFractionEfficiency {
                reference_power_w,
                power_fraction,
                efficiency,
                interpolation,
                generating_efficiency,
            } => MotorLosses::PowerFractionEfficiency {
                reference_power_w: reference_power_w * k,
                power_fraction: power_fraction.clone(),
                efficiency: efficiency.clone(),
                interpolation: *interpolation,
                generating_efficiency: *generating_efficiency,
            },
        };
        MotorParams {
            peak_torque_nm: self.peak_torque_nm * k,
            peak_power_w: self.peak_power_w * k,
            max_speed_rad_s: self.max_speed_rad_s,
            regen_peak_torque_nm: self.regen_peak_torque_nm.map(|t| t * k),
            regen_peak_power_w: self.regen_peak_power_w.map(|p| p * k),
            inertia_kg_m2: self.inertia_kg_m2 * k,
            inverter_efficiency: self.inverter_efficiency,
            losses,
        }
    }

    fn regen_peak_torque(&self) -> f64 {
        self.regen_peak_torque_nm.unwrap_or(self.peak_torque_nm)
    }
    fn regen_peak_power_w(&self) -> f64 {
        self.regen_peak_power_w.unwrap_or(self.peak_power_w)
    }

    /// Largest motoring torque at shaft speed `w` (rad/s): peak torque up to the
    /// base speed, constant power above, nothing beyond the maximum speed.
    #[inline]
    pub fn max_torque(&self, w: f64) -> f64 {
        envelope(
            self.peak_torque_nm,
            self.peak_power_w,
            self.max_speed_rad_s,
            w,
        )
    }

    /// Largest braking torque (a positive number) while generating at speed `w`.
    #[inline]
    pub fn max_regen_torque(&self, w: f64) -> f64 {
        envelope(
            self.regen_peak_torque(),
            self.regen_peak_power_w(),
            self.max_speed_rad_s,
            w,
        )
    }

    /// Electrical power at the machine terminals (AC side), W: mechanical power plus losses.
    #[inline]
    pub fn electrical_power(&self, t: f64, w: f64) -> f64 {
        t * w + self.losses.loss(t, w)
    }

    /// [`MotorParams::electrical_power`] with the copper at resistance factor `copper`.
    #[inline]
    pub fn electrical_power_with_copper(&self, t: f64, w: f64, copper: f64) -> f64 {
        t * w + self.losses.loss_with_copper(t, w, copper)
    }

    /// The torque of `limit`'s sign nearest to `limit` whose DC power at
    /// speed `w` stays within `-charge_w ..= discharge_w` (W, both >= 0):
    /// `limit` itself when its power does, else found by bisection between
    /// zero torque and `limit` (40 halvings: 1e-12 of the span), N m.
    pub fn torque_within_dc_power(
        &self,
        limit: f64,
        w: f64,
        discharge_w: f64,
        charge_w: f64,
    ) -> f64 {
        let ok = |t: f64| {
            let p = self.dc_power(self.electrical_power(t, w));
            (-charge_w..=discharge_w).contains(&p)
        };
        if ok(limit) {
            return limit;
        }
        let (mut inside, mut outside) = (0.0, limit);
        for _ in 0..40 {
            let mid = 0.5 * (inside + outside);
            if ok(mid) {
                inside = mid;
            } else {
                outside = mid;
            }
        }
        inside
    }

    /// DC power drawn by the inverter for a given AC power (negative when generating).
    pub fn dc_power(&self, p_ac: f64) -> f64 {
        inverter_dc_power(
            p_ac,
            self.inverter_efficiency,
            1.0 / self.inverter_efficiency,
        )
    }

    /// Efficiency of the machine alone at torque `t` and speed `w`: mechanical
    /// over electrical power motoring, electrical over mechanical generating;
    /// `None` where no mechanical power flows.
    pub fn efficiency(&self, t: f64, w: f64) -> Option<f64> {
        let p_mech = t * w;
        if p_mech == 0.0 || !p_mech.is_finite() {
            return None;
        }
        let p_elec = self.electrical_power(t, w);
        let eta = if p_mech > 0.0 {
            p_mech / p_elec
        } else {
            p_elec / p_mech
        };
        (eta.is_finite()).then_some(eta.max(0.0))
    }

    /// The machine's efficiency sampled at the centres of a grid of cells over
    /// its range: `speeds` cells from standstill to the top speed, and
    /// `torques_per_side` cells each from zero to the motoring peak and to the
    /// generating peak. Centres never sit on zero speed or torque, where the
    /// efficiency is undefined. For plots.
    pub fn efficiency_grid(&self, speeds: usize, torques_per_side: usize) -> EfficiencyGrid {
        let (ns, nt) = (speeds.max(1), torques_per_side.max(1));
        let centre = |k: usize, n: usize| (k as f64 + 0.5) / n as f64;
        let speed_rad_s: Vec<f64> = (0..ns)
            .map(|i| self.max_speed_rad_s * centre(i, ns))
            .collect();
        let generating = (0..nt)
            .rev()
            .map(|j| -self.regen_peak_torque() * centre(j, nt));
        let motoring = (0..nt).map(|j| self.peak_torque_nm * centre(j, nt));
        let torque_nm: Vec<f64> = generating.chain(motoring).collect();
        let efficiency = torque_nm
            .iter()
            .map(|&t| {
                speed_rad_s
                    .iter()
                    .map(|&w| {
                        let inside = if t >= 0.0 {
                            t <= self.max_torque(w)
                        } else {
                            -t <= self.max_regen_torque(w)
                        };
                        if inside {
                            self.efficiency(t, w)
                        } else {
                            None
                        }
                    })
                    .collect()
            })
            .collect();
        // The envelope on its own, finer speeds from standstill to the top
        // speed, so a plot shows its corner at the base speed.
        let envelope_speed_rad_s: Vec<f64> = (0..=ENVELOPE_POINTS)
            .map(|k| self.max_speed_rad_s * k as f64 / ENVELOPE_POINTS as f64)
            .collect();
        EfficiencyGrid {
            max_motoring_torque_nm: envelope_speed_rad_s
                .iter()
                .map(|&w| self.max_torque(w))
                .collect(),
            max_generating_torque_nm: envelope_speed_rad_s
                .iter()
                .map(|&w| self.max_regen_torque(w))
                .collect(),
            envelope_speed_rad_s,
            speed_rad_s,
            torque_nm,
            efficiency,
        }
    }

    /// Every value in its allowed range.
    pub fn validate(&self) -> Checked {
        check::positive("peak_torque_nm", self.peak_torque_nm)?;
        check::positive("peak_power_kw", self.peak_power_w / 1e3)?;
        check::in_range(
            "max_speed_rpm",
            crate::util::units::rad_s_to_rpm(self.max_speed_rad_s),
            1.0,
            100_000.0,
        )?;
        if let Some(t) = self.regen_peak_torque_nm {
            check::non_negative("regen_peak_torque_nm", t)?;
        }
        if let Some(p) = self.regen_peak_power_w {
            check::non_negative("regen_peak_power_kw", p / 1e3)?;
        }
        check::in_range("inertia_kg_m2", self.inertia_kg_m2, 0.0, 10.0)?;
        check::efficiency("inverter_efficiency", self.inverter_efficiency)?;
        self.losses.validate().map_err(|e| e.within("losses"))
    }
}

const ENVELOPE_POINTS: usize = 200;

/// A machine's efficiency over its operating range (see
/// [`MotorParams::efficiency_grid`]).
#[derive(Debug, Clone, PartialEq)]
pub struct EfficiencyGrid {
    /// The speed axis, rad/s.
    pub speed_rad_s: Vec<f64>,
    /// Ascending, from the generating peak (negative) to the motoring peak.
    pub torque_nm: Vec<f64>,
    /// One row per torque, one column per speed; `None` outside the envelope
    /// or where no mechanical power flows.
    pub efficiency: Vec<Vec<Option<f64>>>,
    /// Speeds of the envelope, from standstill to the top speed.
    pub envelope_speed_rad_s: Vec<f64>,
    /// The envelope at those speeds, N m (both positive).
    pub max_motoring_torque_nm: Vec<f64>,
    /// The envelope at those speeds while generating, N m.
    pub max_generating_torque_nm: Vec<f64>,
}

/// DC power for an AC power through an inverter of efficiency `eta` (and its
/// reciprocal, precomputed by hot callers): P / eta drawn, P eta returned.
#[inline(always)]
pub fn inverter_dc_power(p_ac: f64, eta: f64, inv_eta: f64) -> f64 {
    p_ac * if p_ac >= 0.0 { inv_eta } else { eta }
}

#[inline]
fn envelope(peak_torque: f64, peak_power: f64, max_speed: f64, w: f64) -> f64 {
    let w = w.abs();
    if w > max_speed {
        0.0
    } else if w * peak_torque <= peak_power {
        peak_torque
    } else {
        peak_power / w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn motor(losses: MotorLosses) -> MotorParams {
        MotorParams {
            peak_torque_nm: 200.0,
            peak_power_w: 100e3,
            max_speed_rad_s: 1000.0,
            regen_peak_torque_nm: None,
            regen_peak_power_w: Some(50e3),
            inertia_kg_m2: 0.0,
            inverter_efficiency: 0.97,
            losses,
        }
    }

    #[test]
    fn envelope_has_constant_torque_then_constant_power() {
        let m = motor(MotorLosses::ConstantEfficiency { efficiency: 0.9 });
        assert_eq!(m.max_torque(100.0), 200.0);
        assert_eq!(m.max_torque(1000.0), 100.0);
        assert_eq!(m.max_torque(1000.1), 0.0);
        assert_eq!(m.max_regen_torque(500.0), 100.0);
    }

    #[test]
    fn efficiency_map_losses_are_bilinear_in_efficiency() {
        let m = MotorLosses::EfficiencyMap {
            speed_rad_s: vec![0.0, 100.0],
            torque_nm: vec![0.0, 100.0],
            efficiency: vec![vec![0.8, 0.9], vec![0.8, 0.9]],
        };
        // eta = 0.85 at 50 rad/s; 50 N m -> 2500 W mech.
        assert!((m.loss(50.0, 50.0) - 2500.0 * (1.0 / 0.85 - 1.0)).abs() < 1e-9);
        assert!((m.loss(-50.0, 50.0) - 2500.0 * 0.15).abs() < 1e-9);
        // Beyond the grid: edge value held.
        assert!((m.loss(50.0, 400.0) - 20000.0 * (1.0 / 0.9 - 1.0)).abs() < 1e-9);
    }

    #[test]
    fn loss_maps_read_their_losses_signed_or_by_magnitude() {
        let signed = MotorLosses::LossMap {
            speed_rad_s: vec![0.0, 100.0],
            torque_nm: vec![-100.0, 0.0, 100.0],
            loss_w: vec![vec![50.0, 150.0], vec![0.0, 40.0], vec![100.0, 300.0]],
        };
        // The drag at zero torque while turning; bilinear between the points.
        assert_eq!(signed.loss(0.0, 100.0), 40.0);
        assert!((signed.loss(50.0, 50.0) - 0.5 * (20.0 + 200.0)).abs() < 1e-9);
        assert!((signed.loss(-50.0, 50.0) - 0.5 * (20.0 + 100.0)).abs() < 1e-9);
        let by_magnitude = MotorLosses::LossMap {
            speed_rad_s: vec![0.0, 100.0],
            torque_nm: vec![0.0, 100.0],
            loss_w: vec![vec![0.0, 40.0], vec![100.0, 300.0]],
        };
        assert_eq!(by_magnitude.loss(-100.0, 100.0), 300.0);
        assert!(by_magnitude.validate().is_ok());
        let bad = MotorLosses::LossMap {
            speed_rad_s: vec![0.0, 100.0],
            torque_nm: vec![0.0, 100.0],
            loss_w: vec![vec![0.0, 40.0], vec![-1.0, 300.0]],
        };
        assert!(bad.validate().unwrap_err().field.starts_with("loss_w[1]"));
    }

    #[test]
    fn efficiency_is_power_ratio_both_ways_and_grid_follows_envelope() {
        let m = motor(MotorLosses::ConstantEfficiency { efficiency: 0.9 });
        assert!((m.efficiency(100.0, 100.0).unwrap() - 0.9).abs() < 1e-12);
        assert!((m.efficiency(-100.0, 100.0).unwrap() - 0.9).abs() < 1e-12);
        assert_eq!(m.efficiency(0.0, 100.0), None);
        // 10 speed cells of 100 rad/s, 4 torque cells of 50 N m a side.
        let g = m.efficiency_grid(10, 4);
        assert_eq!(g.speed_rad_s[0], 50.0);
        assert_eq!(g.speed_rad_s[9], 950.0);
        assert_eq!(
            g.torque_nm,
            [-175.0, -125.0, -75.0, -25.0, 25.0, 75.0, 125.0, 175.0]
        );
        // 950 rad/s: motoring up to 105.3 N m, generating down to -52.6 N m.
        let inside: Vec<bool> = g.efficiency.iter().map(|row| row[9].is_some()).collect();
        assert_eq!(
            inside,
            [false, false, false, true, true, true, false, false]
        );
        let k = g
            .envelope_speed_rad_s
            .iter()
            .position(|&w| w == 950.0)
            .unwrap();
        assert!((g.max_motoring_torque_nm[k] - 100e3 / 950.0).abs() < 1e-9);
        assert!((g.max_generating_torque_nm[k] - 50e3 / 950.0).abs() < 1e-9);
        assert_eq!(g.max_motoring_torque_nm[0], 200.0);
        // Every point inside is at the map's 90 %.
        assert!(g
            .efficiency
            .iter()
            .flatten()
            .flatten()
            .all(|e| (e - 0.9).abs() < 1e-12));
    }

    #[test]
    fn power_fraction_efficiency_follows_the_shaft_power_both_ways() {
        // FASTSim-style: 0.84 at no load to 0.95 at 40-60 % of 100 kW.
        let mut m = MotorLosses::PowerFractionEfficiency {
            reference_power_w: 100e3,
            power_fraction: vec![0.0, 0.4, 0.6, 1.0],
            efficiency: vec![0.84, 0.95, 0.95, 0.93],
            interpolation: Interpolation::Linear,
            generating_efficiency: None,
        };
        // 50 kW motoring at 0.95: input 52.63 kW.
        assert!((m.loss(100.0, 500.0) - 50e3 * (1.0 / 0.95 - 1.0)).abs() < 1e-9);
        // 20 kW generating: halfway from 0.84 to 0.95 is 0.895; loss |P| (1 - eta).
        assert!((m.loss(-40.0, 500.0) - 20e3 * (1.0 - 0.895)).abs() < 1e-9);
        // Beyond the reference power the last value holds.
        assert!((m.loss(300.0, 500.0) - 150e3 * (1.0 / 0.93 - 1.0)).abs() < 1e-9);
        m.validate().unwrap();
        // As a step, 20 kW (fraction 0.2) takes the value at 0.0.
        let MotorLosses::PowerFractionEfficiency { interpolation, .. } = &mut m else {
            unreachable!()
        };
        *interpolation = Interpolation::Step;
        assert!((m.loss(-40.0, 500.0) - 20e3 * (1.0 - 0.84)).abs() < 1e-9);
        assert!((m.loss(120.0, 500.0) - 60e3 * (1.0 / 0.95 - 1.0)).abs() < 1e-9);
        // A fixed generating efficiency replaces the curve only when generating.
        let MotorLosses::PowerFractionEfficiency {
            generating_efficiency,
            ..
        } = &mut m
        else {
            unreachable!()
        };
        *generating_efficiency = Some(0.84);
        assert!((m.loss(-100.0, 500.0) - 50e3 * (1.0 - 0.84)).abs() < 1e-9);
        assert!((m.loss(120.0, 500.0) - 60e3 * (1.0 / 0.95 - 1.0)).abs() < 1e-9);
    }

    #[test]
    fn polynomial_losses() {
        let m = MotorLosses::Polynomial {
            kc_w_per_nm2: 0.1,
            ki_w_per_rad_s: 1.0,
            kw_w_per_rad3_s3: 1e-6,
            c_w: 50.0,
        };
        assert_eq!(m.loss(0.0, 0.0), 0.0);
        assert!((m.loss(10.0, 100.0) - (10.0 + 100.0 + 1.0 + 50.0)).abs() < 1e-12);
    }
}
