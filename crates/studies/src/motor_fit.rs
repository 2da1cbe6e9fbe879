//! A machine's losses from measured operating points (torque, speed,
//! electrical power): the loss polynomial of seed 002 (eq. 13), P_loss =
//! kc T^2 + ki |w| + kw |w|^3 + c, fitted by least squares to P_elec - T w.
//! Being physical (copper, iron, windage, fixed), it smooths the measurement
//! noise and extends to the whole torque-speed envelope, where an
//! interpolated map would have to guess; the fit also gives the map over the
//! envelope when a scenario wants one.

use crate::lsq;
use tractive_core::util::units::RPM_PER_RAD_S;
use tractive_io::files::FileError;
use tractive_io::table::NumericCsv;

/// Measured operating points.
#[derive(Debug, Clone, PartialEq)]
pub struct Points {
    /// Shaft torque, N m (negative generating).
    pub torque_nm: Vec<f64>,
    /// Shaft speed, rad/s.
    pub speed_rad_s: Vec<f64>,
    /// Electrical power in, W (negative generating).
    pub elec_power_w: Vec<f64>,
}

/// Read `torque_nm`, `speed_rpm` and `elec_power_w` (or `motor_elec_power_w`)
/// columns, one operating point per row (generating points have negative
/// torque and electrical power).
pub fn read_points(file: &str, text: &str) -> Result<Points, FileError> {
    let t = NumericCsv::parse(file, text)?;
    let col = |names: &[&str]| -> Result<Vec<f64>, FileError> {
        let c = t.require(names)?;
        t.column(c)
    };
    Ok(Points {
        torque_nm: col(&["torque_nm", "motor_torque_nm"])?,
        speed_rad_s: col(&["speed_rpm", "motor_speed_rpm"])?
            .into_iter()
            .map(|r| r / RPM_PER_RAD_S)
            .collect(),
        elec_power_w: col(&["elec_power_w", "motor_elec_power_w"])?,
    })
}

pub use crate::lsq::Estimate;

/// The fitted loss polynomial P = kc T^2 + ki |w| + kw |w|^3 + c (seed 002
/// eq. 13) and how well it explains the points.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LossFit {
    /// Copper-loss coefficient kc, W/(N m)^2.
    pub kc_w_per_nm2: Estimate,
    /// Iron-loss coefficient ki, W/(rad/s).
    pub ki_w_per_rad_s: Estimate,
    /// Windage coefficient kw, W/(rad/s)^3.
    pub kw_w_per_rad3_s3: Estimate,
    /// Constant loss c, W.
    pub c_w: Estimate,
    /// Of the loss, W.
    pub residual_rms_w: f64,
    /// Share of the loss's variance the fit explains.
    pub r_squared: f64,
    /// Operating points fitted.
    pub points: usize,
}

impl LossFit {
    /// The fitted loss at torque `t` (N m) and speed `w` (rad/s), W.
    pub fn loss(&self, t: f64, w: f64) -> f64 {
        let wa = w.abs();
        self.kc_w_per_nm2.value * t * t
            + self.ki_w_per_rad_s.value * wa
            + self.kw_w_per_rad3_s3.value * wa * wa * wa
            + self.c_w.value
    }
}

/// Fit the loss polynomial to the points (those at rest left out: a machine
/// standing still without torque draws no power).
pub fn fit(file: &str, p: &Points) -> Result<LossFit, FileError> {
    let mut x = Vec::new();
    let mut y = Vec::new();
    for k in 0..p.torque_nm.len() {
        let (t, w) = (p.torque_nm[k], p.speed_rad_s[k]);
        if t == 0.0 && w == 0.0 {
            continue;
        }
        let wa = w.abs();
        x.push([t * t, wa, wa * wa * wa, 1.0]);
        y.push(p.elec_power_w[k] - t * w);
    }
    let f = lsq::fit(&x, &y).ok_or_else(|| {
        FileError::file(
            file,
            format!(
                "{} operating points do not spread over torque and speed enough to tell copper, iron, windage and fixed losses apart",
                x.len()
            ),
        )
    })?;
    let coef = |i: usize| Estimate {
        value: f.beta[i],
        ci95: f.ci95(i),
    };
    Ok(LossFit {
        kc_w_per_nm2: coef(0),
        ki_w_per_rad_s: coef(1),
        kw_w_per_rad3_s3: coef(2),
        c_w: coef(3),
        residual_rms_w: f.residual_rms(),
        r_squared: f.r_squared(),
        points: x.len(),
    })
}

/// Points per axis of [`efficiency_map`]: 3 to 50.
pub fn check_map_points(n: usize) -> tractive_core::util::check::Checked {
    if (3..=50).contains(&n) {
        Ok(())
    } else {
        Err(tractive_core::util::check::ParamError::new(
            "map_points",
            format!("{n}: allowed 3 to 50"),
        ))
    }
}

/// An efficiency map as `[motor.losses] kind = "efficiency_map"` takes it.
#[derive(Debug, Clone, PartialEq)]
pub struct EfficiencyTable {
    /// The speed axis, rpm.
    pub speed_rpm: Vec<f64>,
    /// The torque axis, N m.
    pub torque_nm: Vec<f64>,
    /// Efficiency per (torque, speed).
    pub efficiency: Vec<Vec<f64>>,
}

/// The fit as an efficiency map over the envelope (motoring): speeds
/// (rpm) and torques (N m) from a twentieth of the maximum to the maximum,
/// efficiency per (torque, speed), for `[motor.losses] kind = "efficiency_map"`.
pub fn efficiency_map(
    f: &LossFit,
    max_torque_nm: f64,
    max_speed_rpm: f64,
    n: usize,
) -> Result<EfficiencyTable, tractive_core::util::check::ParamError> {
    check_map_points(n)?;
    let axis = |max: f64| -> Vec<f64> {
        (0..n)
            .map(|i| max * (0.05 + 0.95 * i as f64 / (n - 1) as f64))
            .collect()
    };
    let (speeds, torques) = (axis(max_speed_rpm), axis(max_torque_nm));
    let eff = torques
        .iter()
        .map(|&t| {
            speeds
                .iter()
                .map(|&rpm| {
                    let w = rpm / RPM_PER_RAD_S;
                    let mech = t * w;
                    (mech / (mech + f.loss(t, w).max(0.0))).clamp(0.01, 0.999)
                })
                .collect()
        })
        .collect();
    Ok(EfficiencyTable {
        speed_rpm: speeds,
        torque_nm: torques,
        efficiency: eff,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_losses_come_back() {
        let mut p = Points {
            torque_nm: vec![],
            speed_rad_s: vec![],
            elec_power_w: vec![],
        };
        for i in 0..10 {
            for j in 0..10 {
                let (t, w) = (-200.0 + 40.0 * i as f64, 50.0 + 100.0 * j as f64);
                p.torque_nm.push(t);
                p.speed_rad_s.push(w);
                p.elec_power_w
                    .push(t * w + 0.05 * t * t + 0.9 * w + 3e-7 * w * w * w + 120.0);
            }
        }
        let f = fit("t", &p).unwrap();
        assert!((f.kc_w_per_nm2.value - 0.05).abs() < 1e-9);
        assert!((f.ki_w_per_rad_s.value - 0.9).abs() < 1e-7);
        assert!((f.kw_w_per_rad3_s3.value - 3e-7).abs() < 1e-13);
        assert!((f.c_w.value - 120.0).abs() < 1e-5);
        let EfficiencyTable {
            speed_rpm: s,
            torque_nm: t,
            efficiency: e,
        } = efficiency_map(&f, 254.0, 10_390.0, 8).unwrap();
        assert_eq!((s.len(), t.len(), e.len(), e[0].len()), (8, 8, 8, 8));
        assert!(e.iter().flatten().all(|x| (0.01..=0.999).contains(x)));
    }
}
