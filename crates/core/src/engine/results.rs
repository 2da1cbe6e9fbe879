//! Run results: a time series of named columns (units in every name) stored
//! column-major in one preallocated buffer, and a summary.

use serde::Serialize;

use crate::util::units::{KMH_PER_MPS, RPM_PER_RAD_S};

pub use crate::limit::Limit;

/// Column names of the time series. Row 0 is the initial state; row k > 0
/// describes the step from sample k-1 to sample k: speeds and SOC at its end,
/// forces while moving, powers averaged over the step.
pub const COLUMNS: [&str; 33] = [
    "time_s",
    "target_speed_kmh",
    "speed_kmh",
    "acceleration_mps2",
    "distance_m",
    "grade_pct",
    "force_inertia_n",
    "force_rolling_n",
    "force_aero_n",
    "force_grade_n",
    "wheel_force_n",
    "wheel_torque_nm",
    "wheel_speed_rpm",
    "motor_torque_nm",
    "motor_speed_rpm",
    "motor_mech_power_w",
    "motor_elec_power_w",
    "motor_loss_w",
    "inverter_loss_w",
    "driveline_loss_w",
    "battery_current_a",
    "battery_voltage_v",
    "battery_ocv_v",
    "battery_power_w",
    "battery_loss_w",
    "battery_stored_power_w",
    "battery_temp_c",
    "soc_pct",
    "regen_power_w",
    "friction_brake_power_w",
    "aux_power_w",
    "limit_code",
    "speed_deficit_kmh",
];

/// How many columns a time series has, stored and derived.
pub const NCOLS: usize = COLUMNS.len();

/// A full row, in the order of [`COLUMNS`].
pub type Row = [f64; NCOLS];

/// What the engine stores per step, in this order; the other nine columns
/// follow from these on read (see [`TimeSeries::row`]).
pub const STORED: [&str; 24] = [
    "time_s",
    "target_speed_kmh",
    "speed_kmh",
    "distance_m",
    "grade_pct",
    "force_inertia_n",
    "force_rolling_n",
    "force_aero_n",
    "force_grade_n",
    "wheel_speed_rpm",
    "motor_torque_nm",
    "motor_elec_power_w",
    "inverter_loss_w",
    "driveline_loss_w",
    "battery_current_a",
    "battery_voltage_v",
    "battery_ocv_v",
    "battery_power_w",
    "battery_loss_w",
    "battery_stored_power_w",
    "battery_temp_c",
    "soc_pct",
    "friction_brake_power_w",
    "limit_code",
];

/// The columns computed on read, in the order of [`COLUMNS`].
pub const DERIVED: [&str; 9] = [
    "acceleration_mps2",
    "wheel_force_n",
    "wheel_torque_nm",
    "motor_speed_rpm",
    "motor_mech_power_w",
    "motor_loss_w",
    "regen_power_w",
    "aux_power_w",
    "speed_deficit_kmh",
];

/// A stored row, in the order of [`STORED`].
pub type StoredRow = [f64; STORED.len()];

impl crate::engine::accounting::StepRecord {
    /// The step's stored row, in the order of [`STORED`] and in its units.
    #[inline(always)]
    pub(crate) fn stored_row(&self) -> StoredRow {
        [
            self.time_s,
            self.target_mps * KMH_PER_MPS,
            self.speed_mps * KMH_PER_MPS,
            self.distance_m,
            100.0 * self.grade,
            self.inertia_n,
            self.rolling_n,
            self.aero_n,
            self.grade_n,
            self.wheel_speed_rad_s * RPM_PER_RAD_S,
            self.motor_torque_nm,
            self.motor_elec_w,
            self.inverter_loss_w,
            self.driveline_loss_w,
            self.current_a,
            self.terminal_v,
            self.ocv_v,
            self.bus_w,
            self.battery_loss_w,
            self.battery_stored_w,
            self.battery_temp_k - crate::util::units::ZERO_CELSIUS_K,
            100.0 * self.soc,
            self.friction_brake_w,
            self.limit as u8 as f64,
        ]
    }
}

/// Columns of the thermal model, recorded beside the others when the vehicle
/// has one (`vehicle.thermal`); heat flows and loads are means over the step.
pub const THERMAL_COLUMNS: [&str; 10] = [
    "motor_temp_c",
    "inverter_temp_c",
    "coolant_temp_c",
    "motor_heat_w",
    "inverter_heat_w",
    "radiator_heat_w",
    "heat_to_ambient_w",
    "pump_power_w",
    "fan_power_w",
    "torque_derate",
];

/// A thermal row, in the order of [`THERMAL_COLUMNS`].
pub type ThermalRow = [f64; THERMAL_COLUMNS.len()];

/// Columns of the tyre model (`vehicle.tyres`), after the thermal and cabin
/// ones: the slip ratio, the driven axle's normal load and the power slip
/// spends, means over the step.
pub const TYRE_COLUMNS: [&str; 3] = ["slip_ratio", "driven_axle_load_n", "tyre_slip_loss_w"];

/// The running integral of a column of step means (a power in W gives J)
/// from the first row: row k holds the mean over the step ending at
/// `time_s[k]`, so the sum of mean times step is exact at every row.
pub fn cumulative(time_s: &[f64], step_means: &[f64]) -> Vec<f64> {
    let mut sum = 0.0;
    step_means
        .iter()
        .enumerate()
        .map(|(k, x)| {
            if k > 0 {
                sum += x * (time_s[k] - time_s[k - 1]);
            }
            sum
        })
        .collect()
}

/// Columns of the body's pitch on its suspension
/// (`vehicle.tyres.suspension`), after the tyres': the angle (nose-up
/// positive) and its rate at the step's end.
pub const PITCH_COLUMNS: [&str; 2] = ["pitch_rad", "pitch_rate_rad_per_s"];

/// Columns of the cabin model (`vehicle.cabin`): its temperature and the
/// HVAC's electrical power, means over the step.
pub const CABIN_COLUMNS: [&str; 3] = [
    "cabin_temp_c",
    "hvac_heating_power_w",
    "hvac_cooling_power_w",
];

/// The time series. Each step appends one [`StoredRow`] of primary values to
/// a buffer reserved up front; the columns that are functions of those
/// (total wheel force and torque, motor speed and mechanical power, motor loss,
/// regenerated power, aux power, acceleration, speed deficit) are computed when
/// read. Measured on the UDDS benchmark: appending whole rows costs a third of
/// scattering each value into per-column storage, and storing 24 values
/// instead of 33 saves another 6 % of the run.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeSeries {
    rows: Vec<StoredRow>,
    /// Columns of the optional models the vehicle has (thermal, cabin), in
    /// order, and their values row by row (`extra_names.len()` per row).
    extra_names: Vec<&'static str>,
    extra: Vec<f64>,
    wheel_radius_m: f64,
    gear_ratio: f64,
    /// The extra column holding each row's motor-over-wheel ratio (a
    /// gearbox's), when there is one.
    ratio_column: Option<usize>,
}

impl TimeSeries {
    /// Room for `rows` samples of a vehicle with these constants.
    pub fn with_rows(rows: usize, wheel_radius_m: f64, gear_ratio: f64) -> Self {
        TimeSeries {
            rows: Vec::with_capacity(rows),
            extra_names: Vec::new(),
            extra: Vec::new(),
            wheel_radius_m,
            gear_ratio,
            ratio_column: None,
        }
    }

    /// Append a step (by value, so it can be built in place).
    #[inline(always)]
    pub fn push(&mut self, row: StoredRow) {
        self.rows.push(row);
    }

    /// Declare the optional models' columns, before the first row.
    pub fn with_extra_columns(mut self, names: Vec<&'static str>) -> Self {
        self.extra.reserve_exact(self.rows.capacity() * names.len());
        self.ratio_column = names.iter().position(|n| *n == "gear_ratio");
        self.extra_names = names;
        self
    }

    /// Append values of the extra columns for the row just pushed (each
    /// model its own part, in the declared order).
    #[inline]
    pub fn push_extra(&mut self, values: &[f64]) {
        self.extra.extend_from_slice(values);
    }

    /// Names of the extra columns (empty when the vehicle has no optional models).
    pub fn extra_names(&self) -> &[&'static str] {
        &self.extra_names
    }

    /// Row `k`'s extra values.
    pub fn extra_row(&self, k: usize) -> &[f64] {
        let w = self.extra_names.len();
        &self.extra[k * w..(k + 1) * w]
    }

    /// The number of rows (recorded steps, the initial row included).
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether no row was recorded.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The column names, in order.
    pub fn names(&self) -> &'static [&'static str] {
        &COLUMNS
    }

    /// Row `k` with every column, in the order of [`COLUMNS`].
    pub fn row(&self, k: usize) -> Row {
        full_row(&self.rows, k, self.wheel_radius_m, self.ratio_at(k))
    }

    /// The motor-over-wheel ratio at row `k`: the gear's in use with a
    /// gearbox, the driveline's otherwise.
    pub fn ratio_at(&self, k: usize) -> f64 {
        match self.ratio_column {
            Some(c) => self.extra_row(k)[c],
            None => self.gear_ratio,
        }
    }

    /// The ratios the derived columns need: one for every row, or with a
    /// gearbox each row's.
    pub fn ratios(&self) -> Vec<f64> {
        match self.ratio_column {
            Some(_) => (0..self.len()).map(|k| self.ratio_at(k)).collect(),
            None => vec![self.gear_ratio],
        }
    }

    /// The vehicle constants the derived columns need: wheel radius (m) and
    /// gear ratio (with a gearbox, the first gear's; see [`TimeSeries::ratios`]).
    pub fn constants(&self) -> (f64, f64) {
        (self.wheel_radius_m, self.gear_ratio)
    }
}

/// Row `k` of stored rows with every column, in the order of [`COLUMNS`].
fn full_row(rows: &[StoredRow], k: usize, wheel_radius_m: f64, gear_ratio: f64) -> Row {
    let s = &rows[k];
    let [t, target, speed, dist, grade, f_in, f_roll, f_aero, f_grade, wheel_rpm, m_torque, elec, inv_loss, dl_loss, i, v, ocv, p, loss, stored, temp, soc, friction, limit] =
        *s;
    let acceleration = match k {
        0 => 0.0,
        _ => {
            let prev = &rows[k - 1];
            (speed - prev[2]) / KMH_PER_MPS / (t - prev[0])
        }
    };
    let wheel_force = f_in + f_roll + f_aero + f_grade;
    let motor_rpm = wheel_rpm * gear_ratio;
    let mech = m_torque * motor_rpm / RPM_PER_RAD_S;
    let dc = elec + inv_loss;
    [
        t,
        target,
        speed,
        acceleration,
        dist,
        grade,
        f_in,
        f_roll,
        f_aero,
        f_grade,
        wheel_force,
        wheel_force * wheel_radius_m,
        wheel_rpm,
        m_torque,
        motor_rpm,
        mech,
        elec,
        elec - mech,
        inv_loss,
        dl_loss,
        i,
        v,
        ocv,
        p,
        loss,
        stored,
        temp,
        soc,
        if dc < 0.0 { -dc } else { 0.0 },
        friction,
        // Everything on the bus besides the motor's inverter: constant,
        // scheduled and switched loads, pump, fan and HVAC.
        p - dc,
        limit,
        if target > speed { target - speed } else { 0.0 },
    ]
}

impl TimeSeries {
    /// Every row with every column.
    pub fn rows(&self) -> impl ExactSizeIterator<Item = Row> + '_ {
        (0..self.rows.len()).map(|k| self.row(k))
    }

    /// Index of a column by name.
    pub fn index_of(name: &str) -> Option<usize> {
        COLUMNS.iter().position(|c| *c == name)
    }

    /// A copy of the column with this name, if there is one (extra columns too).
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        if let Some(c) = Self::index_of(name) {
            return Some(self.column_at(c));
        }
        let c = self.extra_names.iter().position(|n| *n == name)?;
        Some((0..self.rows.len()).map(|k| self.extra_row(k)[c]).collect())
    }

    /// The [`DERIVED`] columns, each contiguous: column `d` of `n` rows at
    /// `[d n, (d + 1) n)`.
    pub fn derived_columns(&self) -> Vec<f64> {
        derived_columns(&self.rows, self.wheel_radius_m, &self.ratios())
    }

    /// The buffers, moved out without a copy: the stored values row after
    /// row ([`STORED`] order, `len() x 24`) and the extra columns' row after
    /// row ([`TimeSeries::extra_names`] order).
    pub fn into_buffers(self) -> (Vec<f64>, Vec<f64>) {
        (self.rows.into_flattened(), self.extra)
    }

    /// A copy of column `c` (in the order of [`COLUMNS`]).
    pub fn column_at(&self, c: usize) -> Vec<f64> {
        self.rows().map(|r| r[c]).collect()
    }
}

/// Totals of one run. Energies in kWh, positive numbers unless named "change".
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Summary {
    /// The vehicle's name.
    pub vehicle: String,
    /// The cycle's name.
    pub cycle: String,
    /// Time driven, s.
    pub duration_s: f64,
    /// Distance driven, km.
    pub distance_km: f64,
    /// The trace's own distance (none for a pedal replay without a measured
    /// speed: no trace to follow).
    pub trace_distance_km: Option<f64>,
    /// Energy out of the battery terminals while discharging.
    pub battery_energy_out_kwh: f64,
    /// Energy into the battery terminals while charging (regeneration).
    pub battery_energy_in_kwh: f64,
    /// Energy out less energy in at the battery terminals.
    pub battery_net_energy_kwh: f64,
    /// Net battery energy per km driven (none when the run goes nowhere).
    pub energy_wh_per_km: Option<f64>,
    /// Net battery energy per 100 km driven (none when the run goes nowhere).
    pub energy_kwh_per_100km: Option<f64>,
    /// State of charge at the start, 0 to 1.
    pub initial_soc: f64,
    /// State of charge at the end, 0 to 1.
    pub final_soc: f64,
    /// Charge out of the pack while discharging, A h.
    pub charge_out_ah: f64,
    /// Charge into the pack while charging, A h.
    pub charge_in_ah: f64,
    /// Charge through the pack either way, A h (out plus in).
    pub ah_throughput: f64,
    /// Energy through the terminals either way (out plus in).
    pub kwh_throughput: f64,
    /// Energy the motor path returned to the DC bus while braking.
    pub regen_energy_kwh: f64,
    /// Kinetic energy the friction brakes turned to heat.
    pub friction_brake_energy_kwh: f64,
    /// What the auxiliary loads drew from the bus (their demand less what
    /// an empty pack could not give).
    pub aux_energy_kwh: f64,
    /// Each load's demand over the run.
    pub aux_energy_by_load_kwh: std::collections::BTreeMap<String, f64>,
    /// What the loads asked for while the pack was empty (at `soc_min`) and
    /// did not get: they stop rather than take the SOC below its window.
    pub aux_unmet_energy_kwh: f64,
    /// Energy the wheels delivered to the road while driving.
    pub wheel_traction_energy_kwh: f64,
    /// Energy the wheels took back while braking (before the friction brakes).
    pub wheel_regen_energy_kwh: f64,
    /// Mechanical energy at the motor's shaft, driving (out of the motor)
    /// and braking (into it).
    pub motor_shaft_energy_out_kwh: f64,
    /// Mechanical energy into the motor's shaft while braking.
    pub motor_shaft_energy_in_kwh: f64,
    /// Net shaft energy over net battery energy: seed 003's battery-to-motor
    /// energy efficiency E_m / E_b (null when the battery's net energy is
    /// not positive).
    pub battery_to_shaft_efficiency: Option<f64>,
    /// Energy spent against rolling resistance.
    pub rolling_resistance_energy_kwh: f64,
    /// Energy spent against aerodynamic drag.
    pub aero_drag_energy_kwh: f64,
    /// Kinetic energy at the end less at the start.
    pub kinetic_energy_change_kwh: f64,
    /// Potential energy at the end less at the start (climbing is positive).
    pub potential_energy_change_kwh: f64,
    /// Copper, iron and mechanical losses of the motor.
    pub motor_loss_kwh: f64,
    /// Switching and conduction losses of the inverter.
    pub inverter_loss_kwh: f64,
    /// Losses of the gearing and final drive.
    pub driveline_loss_kwh: f64,
    /// Losses in the cells' resistance (and their RC branches).
    pub battery_loss_kwh: f64,
    /// Change of the energy held in the cells' RC branches or polarisation (not a loss).
    pub battery_stored_energy_change_kwh: f64,
    /// The pack's temperature at the end, degC.
    pub battery_final_temp_c: f64,
    /// The pack's highest temperature, degC.
    pub battery_max_temp_c: f64,
    /// Pack mass, given or from the chemistry's specific energy.
    pub battery_mass_kg: Option<f64>,
    /// Battery net energy minus the sum of where it went; zero up to rounding.
    pub energy_balance_residual_kwh: f64,
    /// How the vehicle kept to the trace (none without a trace).
    pub max_speed_deficit_kmh: Option<f64>,
    /// Time spent more than the trace tolerance below the trace.
    pub time_below_trace_s: Option<f64>,
    /// The trace's distance less the distance driven.
    pub distance_lost_km: Option<f64>,
    /// The largest power out of the battery terminals.
    pub max_battery_power_kw: f64,
    /// The largest power into the battery terminals.
    pub max_regen_power_kw: f64,
    /// The largest discharge current, A.
    pub max_battery_current_a: f64,
    /// The lowest terminal voltage, V.
    pub min_battery_voltage_v: f64,
    /// The largest mechanical power at the motor's shaft.
    pub max_motor_power_kw: f64,
    /// Time the motor's torque or power envelope held the driver's demand back.
    pub time_motor_limited_s: f64,
    /// Time the battery's power or current limit held the demand back.
    pub time_battery_limited_s: f64,
    /// Time regeneration was limited (motor, battery or the regen strategy).
    pub time_regen_limited_s: f64,
    /// Steps where even the auxiliary loads asked for more than the pack can transfer.
    pub battery_saturated_steps: usize,
    /// Temperatures and heat flows, when the vehicle has a thermal model.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub thermal: Option<ThermalSummary>,
    /// The driver's tracking and the machine's extremes, in dynamic mode.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub dynamic: Option<DynamicSummary>,
    /// Slip and grip, when the vehicle has tyres (`vehicle.tyres`).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub tyres: Option<TyreSummary>,
    /// Shifts and time in each gear, when the driveline has a gearbox.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub gearbox: Option<GearboxSummary>,
}

/// What a gearbox did over a run.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct GearboxSummary {
    /// Shifts made, up and down.
    pub gear_shifts: usize,
    /// Time spent in each gear, first gear first, s.
    pub time_in_gear_s: Vec<f64>,
    /// Energy the shifts moved out of the rotor into the vehicle (up) or
    /// the other way (down), net, kWh: part of the kinetic energy change.
    pub shift_rotor_energy_kwh: f64,
}

/// What the tyres did over a run.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct TyreSummary {
    /// Energy spent in the driven tyres' contact patches by slip.
    pub tyre_slip_loss_kwh: f64,
    /// Time the tyres' grip held the motor's torque back, driving or braking.
    pub time_traction_limited_s: f64,
    /// The largest slip ratio driving and the most negative braking.
    pub max_slip_ratio: f64,
    /// The most negative slip ratio, braking.
    pub min_slip_ratio: f64,
}

/// What only a dynamic-mode run has: the inner step, the driver's
/// performance indices on the speed error e = target - achieved (m/s; seed
/// 003 eqs. 8-11), and the machine's extremes.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct DynamicSummary {
    /// Which machine model ran (`dc`, `pmsm`, `bldc`, ...).
    pub machine: String,
    /// The inner (electrical) step, s.
    pub inner_step_s: f64,
    /// How many inner steps the run took.
    pub inner_steps: u64,
    /// Integral of |e| dt, m (this and the other indices: none for a pedal
    /// replay without a measured speed, which has no trace to follow).
    pub iae_m: Option<f64>,
    /// Integral of e^2 dt, m^2/s.
    pub ise_m2_per_s: Option<f64>,
    /// Integral of t |e| dt, m s.
    pub itae_m_s: Option<f64>,
    /// Integral of t e^2 dt, m^2.
    pub itse_m2: Option<f64>,
    /// Largest |e| while the trace asks for motion, km/h.
    pub max_tracking_error_kmh: Option<f64>,
    /// Change of the energy in the machine's inductances (in the balance).
    pub machine_stored_energy_change_kwh: f64,
    /// Largest armature (DC) or phase-current amplitude (PMSM), A.
    pub max_machine_current_a: f64,
    /// Time the controller held the current below the driver's request
    /// (current rating, field or voltage limit, battery limit).
    pub time_controller_limited_s: f64,
}

/// The thermal model's totals and extremes (energies in kWh).
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct ThermalSummary {
    /// The motor's highest temperature, degC.
    pub motor_max_temp_c: f64,
    /// The inverter's highest temperature, degC.
    pub inverter_max_temp_c: f64,
    /// The coolant's highest temperature, degC.
    pub coolant_max_temp_c: f64,
    /// The motor's temperature at the end, degC.
    pub motor_final_temp_c: f64,
    /// The inverter's temperature at the end, degC.
    pub inverter_final_temp_c: f64,
    /// The coolant's temperature at the end, degC.
    pub coolant_final_temp_c: f64,
    /// Time each node spent above its `max_temp_c`.
    pub time_motor_above_limit_s: f64,
    /// Time the inverter spent above its `max_temp_c`.
    pub time_inverter_above_limit_s: f64,
    /// Time the coolant spent above its `max_temp_c`.
    pub time_coolant_above_limit_s: f64,
    /// Time the torque envelope was derated for temperature.
    pub time_derated_s: f64,
    /// Motor and inverter losses (and the cells' when the pack is coupled to
    /// the loop), all of which become heat in the network.
    pub heat_generated_kwh: f64,
    /// Heat held in the nodes' thermal masses at the end less at the start.
    pub heat_stored_kwh: f64,
    /// Heat the network gave to the ambient air.
    pub heat_to_ambient_kwh: f64,
    /// Of the heat to ambient, what the radiator rejected.
    pub radiator_heat_kwh: f64,
    /// Heat generated minus heat stored and to ambient; zero up to rounding.
    pub thermal_balance_residual_kwh: f64,
}

/// A finished run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimResult {
    /// The run's totals.
    pub summary: Summary,
    /// The time series, when the options ask for one.
    pub timeseries: Option<TimeSeries>,
}

/// [`TimeSeries::derived_columns`] of stored rows handed out by
/// [`TimeSeries::into_buffers`], with the run's wheel radius and
/// [`TimeSeries::ratios`] (one, or one per row).
pub fn derived_columns(rows: &[StoredRow], wheel_radius_m: f64, ratios: &[f64]) -> Vec<f64> {
    let n = rows.len();
    let at: [usize; DERIVED.len()] =
        std::array::from_fn(|d| TimeSeries::index_of(DERIVED[d]).unwrap_or(0));
    let mut out = vec![0.0; DERIVED.len() * n];
    for k in 0..n {
        // One ratio for all rows, or one per row (a gearbox's).
        let ratio = match ratios {
            [one] => *one,
            each => each.get(k).copied().unwrap_or(f64::NAN),
        };
        let r = full_row(rows, k, wheel_radius_m, ratio);
        for (d, &c) in at.iter().enumerate() {
            out[d * n + k] = r[c];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stored_and_derived_columns_together_are_every_column_once() {
        let mut all: Vec<&str> = STORED.iter().chain(DERIVED.iter()).copied().collect();
        all.sort_unstable();
        let mut columns = COLUMNS.to_vec();
        columns.sort_unstable();
        assert_eq!(all, columns);
    }

    #[test]
    fn the_buffers_hold_what_the_rows_read() {
        let mut ts = TimeSeries::with_rows(3, 0.3, 8.0);
        for k in 0..3 {
            let mut row = [0.0; STORED.len()];
            for (j, x) in row.iter_mut().enumerate() {
                *x = (k * 100 + j) as f64 + 0.5;
            }
            ts.push(row);
        }
        let derived = ts.derived_columns();
        let rows: Vec<Row> = ts.rows().collect();
        for (d, name) in DERIVED.iter().enumerate() {
            let c = TimeSeries::index_of(name).unwrap();
            for (k, r) in rows.iter().enumerate() {
                assert_eq!(derived[d * 3 + k], r[c], "{name} row {k}");
            }
        }
        let (stored, extra) = ts.into_buffers();
        assert!(extra.is_empty());
        for (j, name) in STORED.iter().enumerate() {
            let c = TimeSeries::index_of(name).unwrap();
            for (k, r) in rows.iter().enumerate() {
                assert_eq!(stored[k * STORED.len() + j], r[c], "{name} row {k}");
            }
        }
    }
}
