//! GPS traces to drive cycles: GPX files, or CSV with time, latitude and
//! longitude (elevation and the receiver's speed optional).
//!
//! Positions are noisy (a few metres horizontally, more vertically), and
//! differentiating them raw gives speeds off by metres per second at 1 Hz.
//! So each coordinate goes through a Rauch-Tung-Striebel smoother (a Kalman
//! filter run forward, then backward) with a constant-velocity model: the
//! smoothed velocity is the speed, without the lag of a moving average and
//! with irregular sampling handled exactly. A receiver's own (Doppler) speed,
//! when every fix has one, is used instead. Speeds below `stop_speed_mps` are
//! stops, held at zero. Elevation is smoothed the same way against distance
//! travelled, not time, with the grade as the model's rate; fixes whose
//! elevation lies more than four standard deviations off the first pass are
//! dropped as outliers and the pass repeated. The result is resampled at a
//! fixed step. Distance is the haversine sum over the smoothed positions
//! (sphere of mean radius 6 371 008.8 m: within 0.5 % of the ellipsoid).

use quick_xml::events::Event;
use quick_xml::Reader;
use tractive_core::Cycle;

use crate::files::FileError;

const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// One GPS fix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// Seconds since the first fix.
    pub time_s: f64,
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Elevation above the ellipsoid or sea level as the receiver gives it, m.
    pub elevation_m: Option<f64>,
    /// The receiver's speed over ground, m/s.
    pub speed_mps: Option<f64>,
}

/// How a trace is cleaned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsOptions {
    /// Step of the cycle, s.
    pub step_s: f64,
    /// Horizontal position noise of the receiver (1 sigma per axis), m.
    pub position_noise_m: f64,
    /// Vertical noise, m.
    pub elevation_noise_m: f64,
    /// Moving less than this over ten seconds is a stop, m/s (default 0.8:
    /// about 3 km/h, walking pace).
    pub stop_speed_mps: f64,
    /// Largest grade kept, rise over run.
    pub max_grade: f64,
}

impl GpsOptions {
    /// The options in their allowed ranges: the step 0.01 to 60 s, the
    /// position noise 0.01 to 100 m, the elevation noise 0.01 to 200 m,
    /// the stop speed 0 to 5 m/s, the largest grade 0 to 1.
    pub fn validate(&self) -> tractive_core::util::check::Checked {
        use tractive_core::util::check::in_range;
        in_range("step_s", self.step_s, 0.01, 60.0)?;
        in_range("position_noise_m", self.position_noise_m, 0.01, 100.0)?;
        in_range("elevation_noise_m", self.elevation_noise_m, 0.01, 200.0)?;
        in_range("stop_speed_mps", self.stop_speed_mps, 0.0, 5.0)?;
        in_range("max_grade", self.max_grade, 0.0, 1.0)
    }
}

impl Default for GpsOptions {
    fn default() -> Self {
        GpsOptions {
            step_s: 1.0,
            position_noise_m: 3.0,
            elevation_noise_m: 6.0,
            stop_speed_mps: 0.8,
            max_grade: 0.3,
        }
    }
}

/// What the cleaning found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GpsReport {
    /// Fixes read.
    pub fixes: usize,
    /// Along the smoothed positions, km.
    pub gps_distance_km: f64,
    /// Whether the speed is the receiver's own.
    pub receiver_speed: bool,
    /// Whether the trace carried elevations (the grade comes from them).
    pub elevation: bool,
    /// Elevations dropped as outliers (a jump no road climbs).
    pub elevation_outliers: usize,
    /// Fixes left out: apart from the track by a jump in time longer than
    /// [`MAX_GAP_S`] (a receiver's week rollover stamps a fix years away),
    /// and what was done, in words.
    pub dropped_fixes: usize,
    /// What the cleaning changed that the user should know.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// The longest gap between two fixes of one track, s (ten minutes: a
/// longer gap is a receiver outage or a stray time stamp; the track is
/// split there and its longest part kept).
pub const MAX_GAP_S: f64 = 600.0;

/// Whether a CSV header looks like a GPS log (it names latitude and longitude).
pub fn is_gps_csv(text: &str) -> bool {
    let header = text
        .lines()
        .find(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .unwrap_or("")
        .to_ascii_lowercase();
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    cols.iter().any(|c| LAT.contains(c)) && cols.iter().any(|c| LON.contains(c))
}

const LAT: [&str; 3] = ["lat", "latitude", "lat_deg"];
const LON: [&str; 4] = ["lon", "lng", "longitude", "lon_deg"];

/// A track point being read.
struct Pending {
    lat: f64,
    lon: f64,
    time: Option<String>,
    ele: Option<f64>,
    speed: Option<f64>,
}

/// Fixes of a GPX file's track points (`trkpt`, or `rtept` with times).
pub fn parse_gpx(file: &str, text: &str) -> Result<Vec<Fix>, FileError> {
    let mut reader = Reader::from_str(text);
    let mut fixes = Vec::new();
    let mut point: Option<Pending> = None;
    let mut field: Option<&'static str> = None;
    let mut t0: Option<f64> = None;
    // Where a byte is, as file:line:column.
    let place = |at: u64| {
        let (l, c) = crate::locate::line_col(text, at as usize);
        format!("{file}:{l}:{c}")
    };
    let mut point_at = 0;
    loop {
        let at = reader.buffer_position();
        let event = reader.read_event().map_err(|e| {
            FileError::file(
                &place(reader.error_position()),
                format!("not valid XML (byte {at}): {e}"),
            )
        })?;
        match event {
            Event::Start(e) | Event::Empty(e)
                if matches!(e.local_name().as_ref(), "trkpt" | "rtept") =>
            {
                let n = fixes.len() + 1;
                point_at = at;
                if fixes.len() >= tractive_core::cycle::MAX_SAMPLES {
                    return Err(FileError::file(
                        &place(at),
                        format!(
                            "more than {} track points; a trace may have at most that many",
                            tractive_core::cycle::MAX_SAMPLES
                        ),
                    ));
                }
                let mut lat = None;
                let mut lon = None;
                for a in e.attributes().flatten() {
                    let v = a.value.trim().parse::<f64>().ok();
                    match a.key.local_name().as_ref() {
                        "lat" => lat = v,
                        "lon" => lon = v,
                        _ => {}
                    }
                }
                let (Some(lat), Some(lon)) = (lat, lon) else {
                    return Err(FileError::file(
                        &place(at),
                        format!("track point {n}: lat and lon must be numbers"),
                    ));
                };
                point = Some(Pending {
                    lat,
                    lon,
                    time: None,
                    ele: None,
                    speed: None,
                });
            }
            Event::Start(e) => {
                field = match e.local_name().as_ref() {
                    "time" => Some("time"),
                    "ele" => Some("ele"),
                    "speed" => Some("speed"),
                    _ => None,
                };
            }
            Event::Text(t) => {
                if let (Some(f), Some(p)) = (field, point.as_mut()) {
                    let s = t.as_ref().trim().to_string();
                    let n = fixes.len() + 1;
                    let num = || {
                        s.parse::<f64>()
                            .ok()
                            .filter(|x| x.is_finite())
                            .ok_or_else(|| {
                                FileError::file(
                                    &place(at),
                                    format!("track point {n}: {f} '{s}' is not a number"),
                                )
                            })
                    };
                    match f {
                        "time" => p.time = Some(s.clone()),
                        "ele" => p.ele = Some(num()?),
                        _ => p.speed = Some(num()?),
                    }
                }
            }
            Event::End(e) => {
                if matches!(e.local_name().as_ref(), "trkpt" | "rtept") {
                    if let Some(Pending {
                        lat,
                        lon,
                        time,
                        ele,
                        speed,
                    }) = point.take()
                    {
                        let n = fixes.len() + 1;
                        let Some(time) = time else {
                            return Err(FileError::file(
                                &place(point_at),
                                format!("track point {n} has no <time>: a cycle needs times"),
                            ));
                        };
                        let t = parse_time(&time).ok_or_else(|| {
                            FileError::file(&place(point_at), format!("track point {n}: time '{time}' is not ISO 8601 (2024-05-01T08:00:00Z)"))
                        })?;
                        let t0 = *t0.get_or_insert(t);
                        fixes.push(Fix {
                            time_s: t - t0,
                            lat_deg: lat,
                            lon_deg: lon,
                            elevation_m: ele,
                            speed_mps: speed,
                        });
                    }
                }
                field = None;
            }
            Event::Eof => break,
            _ => {}
        }
    }
    Ok(fixes)
}

/// Seconds since 1970 of an ISO 8601 time: `YYYY-MM-DDTHH:MM:SS[.fff][Z|+hh:mm]`.
pub fn parse_time(s: &str) -> Option<f64> {
    let s = s.trim();
    let (date, rest) = s.split_once(['T', ' '])?;
    let mut d = date.split('-');
    let (y, m, day): (i64, i64, i64) = (
        d.next()?.parse().ok()?,
        d.next()?.parse().ok()?,
        d.next()?.parse().ok()?,
    );
    let (clock, offset_s) = if let Some(c) = rest.strip_suffix('Z') {
        (c, 0.0)
    } else if let Some(i) = rest.rfind(['+', '-']).filter(|&i| i >= 5) {
        let (c, off) = rest.split_at(i);
        let sign = if off.starts_with('-') { -1.0 } else { 1.0 };
        let mut hm = off[1..].split(':');
        let h: f64 = hm.next()?.parse().ok()?;
        let mi: f64 = hm.next().unwrap_or("0").parse().ok()?;
        (c, sign * (h * 3600.0 + mi * 60.0))
    } else {
        (rest, 0.0)
    };
    let mut c = clock.split(':');
    let (h, mi, sec): (f64, f64, f64) = (
        c.next()?.parse().ok()?,
        c.next()?.parse().ok()?,
        c.next().unwrap_or("0").parse().ok()?,
    );
    if !(1..=12).contains(&m) || !(1..=31).contains(&day) {
        return None;
    }
    // Days from the civil date (Howard Hinnant's algorithm).
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + day - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    Some(days as f64 * 86_400.0 + h * 3600.0 + mi * 60.0 + sec - offset_s)
}

/// Fixes of a CSV log: `time_s` (or an ISO `time`), `lat`/`latitude`,
/// `lon`/`longitude`, optional `elevation_m`/`ele`/`alt_m`, optional
/// `speed_mps`/`speed_kmh`.
pub fn parse_gps_csv(file: &str, text: &str) -> Result<Vec<Fix>, FileError> {
    let t = crate::table::NumericCsv::parse(file, text)?;
    let need = |names: &[&str]| t.require(names);
    let lat = t.column(need(&LAT)?)?;
    let lon = t.column(need(&LON)?)?;
    let time = match t.find(&["time_s"]) {
        Some(c) => t.column(c)?,
        None => {
            let c = need(&["time", "timestamp"])?;
            let raw = t.text_column(c);
            let mut out = Vec::with_capacity(raw.len());
            for (i, s) in raw.iter().enumerate() {
                out.push(parse_time(s).ok_or_else(|| {
                    FileError::file(
                        file,
                        format!(
                            "data row {}: time '{s}' is neither seconds (time_s) nor ISO 8601",
                            i + 1
                        ),
                    )
                })?);
            }
            let t0 = out.first().copied().unwrap_or(0.0);
            out.iter().map(|x| x - t0).collect()
        }
    };
    let optional = |names: &[&str], scale: f64| -> Result<Option<Vec<f64>>, FileError> {
        t.find(names)
            .map(|c| {
                t.column_with_gaps(c)
                    .map(|v| v.into_iter().map(|x| x * scale).collect())
            })
            .transpose()
    };
    let ele = optional(&["elevation_m", "ele", "alt_m", "altitude_m"], 1.0)?;
    let speed = match optional(&["speed_mps"], 1.0)? {
        Some(s) => Some(s),
        None => optional(&["speed_kmh"], 1.0 / 3.6)?,
    };
    Ok((0..lat.len())
        .map(|i| Fix {
            time_s: time[i],
            lat_deg: lat[i],
            lon_deg: lon[i],
            elevation_m: ele.as_ref().map(|e| e[i]).filter(|x| !x.is_nan()),
            speed_mps: speed.as_ref().map(|s| s[i]).filter(|x| !x.is_nan()),
        })
        .collect())
}

/// Great-circle distance between two points, m.
pub fn haversine_m(lat1: f64, lon1: f64, lat2: f64, lon2: f64) -> f64 {
    let (p1, p2) = (lat1.to_radians(), lat2.to_radians());
    let dp = p2 - p1;
    let dl = (lon2 - lon1).to_radians();
    let a = (dp / 2.0).sin().powi(2) + p1.cos() * p2.cos() * (dl / 2.0).sin().powi(2);
    2.0 * EARTH_RADIUS_M * a.sqrt().min(1.0).asin()
}

/// Rauch-Tung-Striebel smoothing of `z` (None: no measurement) at steps `dx`
/// (dx[0] unused) with a constant-rate model: state (value, rate), process
/// noise `q` on the rate (white, per unit of x), measurement noise `r`
/// (variance). Returns (value, rate) per sample.
fn rts(z: &[Option<f64>], dx: &[f64], q: f64, r: f64) -> Vec<(f64, f64)> {
    let n = z.len();
    type M = [[f64; 2]; 2];
    let mut xf = vec![[0.0; 2]; n];
    let mut pf: Vec<M> = vec![[[0.0; 2]; 2]; n];
    let mut xp = vec![[0.0; 2]; n];
    let mut pp: Vec<M> = vec![[[0.0; 2]; 2]; n];
    let first = z.iter().flatten().next().copied().unwrap_or(0.0);
    let mut x = [first, 0.0];
    let mut p: M = [[r.max(1e-12) * 100.0, 0.0], [0.0, 1e6]];
    for k in 0..n {
        if k > 0 {
            let h = dx[k];
            // Predict: F = [[1, h], [0, 1]], Q = q [[h^3/3, h^2/2], [h^2/2, h]].
            x = [x[0] + h * x[1], x[1]];
            p = [
                [
                    p[0][0] + h * (p[1][0] + p[0][1]) + h * h * p[1][1] + q * h * h * h / 3.0,
                    p[0][1] + h * p[1][1] + q * h * h / 2.0,
                ],
                [p[1][0] + h * p[1][1] + q * h * h / 2.0, p[1][1] + q * h],
            ];
        }
        xp[k] = x;
        pp[k] = p;
        if let Some(m) = z[k] {
            let s = p[0][0] + r;
            let k0 = p[0][0] / s;
            let k1 = p[1][0] / s;
            let innov = m - x[0];
            x = [x[0] + k0 * innov, x[1] + k1 * innov];
            p = [
                [(1.0 - k0) * p[0][0], (1.0 - k0) * p[0][1]],
                [p[1][0] - k1 * p[0][0], p[1][1] - k1 * p[0][1]],
            ];
        }
        xf[k] = x;
        pf[k] = p;
    }
    // Backward pass: C = Pf F^T Pp(k+1)^-1.
    let mut xs = xf.clone();
    let mut ps = pf.clone();
    for k in (0..n.saturating_sub(1)).rev() {
        let h = dx[k + 1];
        let a = pf[k];
        // Pf F^T
        let pft = [
            [a[0][0] + h * a[0][1], a[0][1]],
            [a[1][0] + h * a[1][1], a[1][1]],
        ];
        let b = pp[k + 1];
        let det = b[0][0] * b[1][1] - b[0][1] * b[1][0];
        if det.abs() < 1e-300 {
            continue;
        }
        let inv = [
            [b[1][1] / det, -b[0][1] / det],
            [-b[1][0] / det, b[0][0] / det],
        ];
        let c = [
            [
                pft[0][0] * inv[0][0] + pft[0][1] * inv[1][0],
                pft[0][0] * inv[0][1] + pft[0][1] * inv[1][1],
            ],
            [
                pft[1][0] * inv[0][0] + pft[1][1] * inv[1][0],
                pft[1][0] * inv[0][1] + pft[1][1] * inv[1][1],
            ],
        ];
        let d = [xs[k + 1][0] - xp[k + 1][0], xs[k + 1][1] - xp[k + 1][1]];
        xs[k] = [
            xf[k][0] + c[0][0] * d[0] + c[0][1] * d[1],
            xf[k][1] + c[1][0] * d[0] + c[1][1] * d[1],
        ];
        let e = [
            [ps[k + 1][0][0] - b[0][0], ps[k + 1][0][1] - b[0][1]],
            [ps[k + 1][1][0] - b[1][0], ps[k + 1][1][1] - b[1][1]],
        ];
        // Ps = Pf + C (Ps' - Pp') C^T
        let ce = [
            [
                c[0][0] * e[0][0] + c[0][1] * e[1][0],
                c[0][0] * e[0][1] + c[0][1] * e[1][1],
            ],
            [
                c[1][0] * e[0][0] + c[1][1] * e[1][0],
                c[1][0] * e[0][1] + c[1][1] * e[1][1],
            ],
        ];
        ps[k] = [
            [
                a[0][0] + ce[0][0] * c[0][0] + ce[0][1] * c[0][1],
                a[0][1] + ce[0][0] * c[1][0] + ce[0][1] * c[1][1],
            ],
            [
                a[1][0] + ce[1][0] * c[0][0] + ce[1][1] * c[0][1],
                a[1][1] + ce[1][0] * c[1][0] + ce[1][1] * c[1][1],
            ],
        ];
    }
    xs.into_iter().map(|x| (x[0], x[1])).collect()
}

/// White-noise acceleration of road traffic, m^2/s^3: accelerations of about
/// 1 m/s^2 changing over a few seconds.
const TRAFFIC_ACCEL_PSD: f64 = 0.5;
/// How fast a road's grade changes with distance, (rise/run)^2 per m: about
/// 2 % over 100 m.
const GRADE_CHANGE_PSD: f64 = 4e-6;

/// A drive cycle from GPS fixes, with what the cleaning found.
pub fn to_cycle(
    file: &str,
    name: &str,
    fixes: &[Fix],
    o: &GpsOptions,
) -> Result<(Cycle, GpsReport), FileError> {
    o.validate()
        .map_err(|e| FileError::file(file, format!("GPS options: {e}")))?;
    if fixes.len() < 2 {
        return Err(FileError::file(
            file,
            format!("{} GPS fix(es); a cycle needs at least 2", fixes.len()),
        ));
    }
    let (kept, warnings) = longest_track(fixes);
    let dropped_fixes = fixes.len() - kept.len();
    let fixes = &kept[..];
    if fixes.len() < 2 {
        return Err(FileError::file(
            file,
            format!("no two fixes within {MAX_GAP_S} s of each other; a cycle needs at least 2"),
        ));
    }
    for (i, f) in fixes.iter().enumerate() {
        if !(f.lat_deg.abs() <= 90.0 && f.lon_deg.abs() <= 180.0) {
            return Err(FileError::file(
                file,
                format!(
                    "fix {}: latitude {} / longitude {} out of range",
                    i + 1,
                    f.lat_deg,
                    f.lon_deg
                ),
            ));
        }
        if i > 0 && f.time_s <= fixes[i - 1].time_s {
            return Err(FileError::file(
                file,
                format!(
                    "fix {}: time {} s is not after the previous fix's {} s; times must increase",
                    i + 1,
                    f.time_s,
                    fixes[i - 1].time_s
                ),
            ));
        }
    }
    let n = fixes.len();
    let dt: Vec<f64> = (0..n)
        .map(|i| {
            if i == 0 {
                0.0
            } else {
                fixes[i].time_s - fixes[i - 1].time_s
            }
        })
        .collect();
    let lat0 = fixes[0].lat_deg.to_radians();
    // Each axis in metres from the first fix (the small-area scale only sets the noise).
    let north_m_per_deg = EARTH_RADIUS_M * std::f64::consts::PI / 180.0;
    let east_m_per_deg = north_m_per_deg * lat0.cos().max(1e-6);
    let r = o.position_noise_m.powi(2);
    let lat = rts(
        &fixes
            .iter()
            .map(|f| Some((f.lat_deg - fixes[0].lat_deg) * north_m_per_deg))
            .collect::<Vec<_>>(),
        &dt,
        TRAFFIC_ACCEL_PSD,
        r,
    );
    let lon = rts(
        &fixes
            .iter()
            .map(|f| Some((f.lon_deg - fixes[0].lon_deg) * east_m_per_deg))
            .collect::<Vec<_>>(),
        &dt,
        TRAFFIC_ACCEL_PSD,
        r,
    );
    let smoothed: Vec<(f64, f64)> = lat
        .iter()
        .zip(&lon)
        .map(|(a, b)| {
            (
                fixes[0].lat_deg + a.0 / north_m_per_deg,
                fixes[0].lon_deg + b.0 / east_m_per_deg,
            )
        })
        .collect();
    let mut gps_dist = vec![0.0; n];
    for i in 1..n {
        gps_dist[i] = gps_dist[i - 1]
            + haversine_m(
                smoothed[i - 1].0,
                smoothed[i - 1].1,
                smoothed[i].0,
                smoothed[i].1,
            );
    }
    let receiver_speed = fixes.iter().all(|f| f.speed_mps.is_some());
    // Stopped where the smoothed track moves less than the stop speed over
    // the window either side: the speed's magnitude itself never reaches
    // zero under noise (it is Rayleigh-distributed).
    let mut stopped: Vec<bool> = (0..n)
        .map(|i| {
            let (a, b) = (window_start(fixes, i), window_end(fixes, i));
            let moved = haversine_m(smoothed[a].0, smoothed[a].1, smoothed[b].0, smoothed[b].1);
            moved < o.stop_speed_mps * (fixes[b].time_s - fixes[a].time_s)
        })
        .collect();
    drop_short_moves(fixes, &mut stopped);
    let speed: Vec<f64> = (0..n)
        .map(|i| {
            if receiver_speed {
                let v = fixes[i].speed_mps.unwrap_or(0.0).max(0.0);
                return if v < o.stop_speed_mps { 0.0 } else { v };
            }
            if stopped[i] {
                return 0.0;
            }
            // The east rate is scaled to this latitude's metres.
            let scale = smoothed[i].0.to_radians().cos() / lat0.cos().max(1e-6);
            (lat[i].1.powi(2) + (lon[i].1 * scale).powi(2)).sqrt()
        })
        .collect();

    // Resample at the step.
    let duration = fixes[n - 1].time_s;
    let steps = tractive_core::cycle::axis_samples("the resampled track", duration, o.step_s)
        .map_err(|m| FileError::file(file, m))?
        - 1;
    let mut time = Vec::with_capacity(steps + 1);
    let mut v = Vec::with_capacity(steps + 1);
    let mut j = 0;
    for k in 0..=steps {
        let t = k as f64 * o.step_s;
        while j + 2 < n && fixes[j + 1].time_s <= t {
            j += 1;
        }
        let (t0, t1) = (fixes[j].time_s, fixes[j + 1].time_s);
        let w = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
        time.push(t);
        v.push(speed[j] + w * (speed[j + 1] - speed[j]));
    }
    let mut cycle = Cycle::new(name, time, v).map_err(|e| FileError::file(file, e.to_string()))?;

    // Elevation against distance travelled, outliers dropped.
    let has_elevation = fixes.iter().filter(|f| f.elevation_m.is_some()).count() >= 2;
    let mut outliers = 0;
    if has_elevation {
        let ds: Vec<f64> = (0..n)
            .map(|i| {
                if i == 0 {
                    0.0
                } else {
                    gps_dist[i] - gps_dist[i - 1]
                }
            })
            .collect();
        let mut z: Vec<Option<f64>> = fixes.iter().map(|f| f.elevation_m).collect();
        let re = o.elevation_noise_m.powi(2);
        let mut fit = rts(&z, &ds, GRADE_CHANGE_PSD, re);
        for (k, zk) in z.iter_mut().enumerate() {
            if let Some(h) = *zk {
                if (h - fit[k].0).abs() > 4.0 * o.elevation_noise_m {
                    *zk = None;
                    outliers += 1;
                }
            }
        }
        if outliers > 0 {
            fit = rts(&z, &ds, GRADE_CHANGE_PSD, re);
        }
        // The cycle's own distance runs a little off the GPS one: map by share.
        let cycle_dist =
            tractive_core::cycle::cumulative_distance(cycle.time_s(), cycle.speed_mps());
        let (total_c, total_g) = (cycle_dist[cycle_dist.len() - 1], gps_dist[n - 1]);
        let grades: Vec<f64> = fit
            .iter()
            .map(|f| f.1.clamp(-o.max_grade, o.max_grade))
            .collect();
        let per_sample: Vec<f64> = cycle_dist
            .iter()
            .map(|d| {
                let s = if total_c > 0.0 {
                    d / total_c * total_g
                } else {
                    0.0
                };
                at_distance(&gps_dist, &grades, s)
            })
            .collect();
        cycle = cycle
            .with_grade_per_sample(&per_sample)
            .map_err(|e| FileError::file(file, e.to_string()))?;
    }
    let report = GpsReport {
        fixes: n,
        gps_distance_km: gps_dist[n - 1] / 1000.0,
        receiver_speed,
        elevation: has_elevation,
        elevation_outliers: outliers,
        dropped_fixes,
        warnings,
    };
    Ok((cycle, report))
}

/// The longest run of fixes with no jump in time over [`MAX_GAP_S`],
/// its times from its own first fix, and a warning for what was left out.
fn longest_track(fixes: &[Fix]) -> (Vec<Fix>, Vec<String>) {
    let mut best = 0..0;
    let mut start = 0;
    for i in 1..=fixes.len() {
        let breaks = i == fixes.len() || {
            // Far apart either way; a small step back stays in the track,
            // to be reported as out of order.
            let step = fixes[i].time_s - fixes[i - 1].time_s;
            step.is_nan() || step.abs() > MAX_GAP_S
        };
        if breaks {
            if i - start > best.len() {
                best = start..i;
            }
            start = i;
        }
    }
    let t0 = fixes[best.start].time_s;
    let kept: Vec<Fix> = fixes[best.clone()]
        .iter()
        .map(|f| Fix {
            time_s: f.time_s - t0,
            ..*f
        })
        .collect();
    let mut warnings = Vec::new();
    if kept.len() < fixes.len() {
        warnings.push(format!(
            "{} of {} GPS fixes left out: the track was split where fixes are more than {MAX_GAP_S} s apart, and fixes {} to {} kept (a stray time stamp, e.g. a receiver's week rollover, or an outage)",
            fixes.len() - kept.len(),
            fixes.len(),
            best.start + 1,
            best.end
        ));
    }
    (kept, warnings)
}

/// Half the window over which a stop is judged, s: with a few metres of
/// noise per fix, telling standing from creeping at walking pace takes about
/// ten seconds of track.
const STOP_WINDOW_S: f64 = 5.0;
/// A stretch of motion shorter than this between two stops is noise, s.
const MIN_MOVE_S: f64 = 3.0;

fn window_start(fixes: &[Fix], i: usize) -> usize {
    let t = fixes[i].time_s - STOP_WINDOW_S;
    fixes[..=i].partition_point(|f| f.time_s < t).min(i)
}

fn window_end(fixes: &[Fix], i: usize) -> usize {
    let t = fixes[i].time_s + STOP_WINDOW_S;
    (i + fixes[i..].partition_point(|f| f.time_s <= t))
        .saturating_sub(1)
        .max(i)
}

/// Motion shorter than [`MIN_MOVE_S`] between two stops becomes part of the stop.
fn drop_short_moves(fixes: &[Fix], stopped: &mut [bool]) {
    let mut k = 0;
    while k < stopped.len() {
        if stopped[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k < stopped.len() && !stopped[k] {
            k += 1;
        }
        let bounded = start > 0 && k < stopped.len();
        if bounded && fixes[k].time_s - fixes[start - 1].time_s <= MIN_MOVE_S + 1.0 {
            stopped[start..k].iter_mut().for_each(|s| *s = true);
        }
    }
}

/// y at x over non-decreasing xs (a stop repeats a distance: its first value
/// holds there), edge values held outside.
fn at_distance(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let i = xs.partition_point(|&b| b <= x);
    if i == 0 {
        return ys[0];
    }
    if i >= xs.len() {
        return ys[ys.len() - 1];
    }
    let (x0, x1) = (xs[i - 1], xs[i]);
    let w = if x1 > x0 { (x - x0) / (x1 - x0) } else { 0.0 };
    ys[i - 1] + w * (ys[i] - ys[i - 1])
}

/// A GPX or GPS CSV file's text as a cycle named `name`.
pub fn cycle_from_text(
    file: &str,
    name: &str,
    text: &str,
    o: &GpsOptions,
) -> Result<(Cycle, GpsReport), FileError> {
    let fixes = if file.to_ascii_lowercase().ends_with(".gpx") || text.trim_start().starts_with('<')
    {
        parse_gpx(file, text)?
    } else {
        parse_gps_csv(file, text)?
    };
    to_cycle(file, name, &fixes, o)
}

/// A GPS trace file (GPX, or CSV with latitude and longitude) as a cycle
/// named after the file's stem, read through the size-bounded reader.
pub fn cycle_from_file(
    path: &std::path::Path,
    o: &GpsOptions,
) -> Result<(Cycle, GpsReport), FileError> {
    let text = crate::files::read_text(path)?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    cycle_from_text(&path.display().to_string(), &name, &text, o)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iso_times() {
        assert_eq!(parse_time("1970-01-01T00:00:00Z"), Some(0.0));
        assert_eq!(parse_time("2000-03-01T00:00:00Z"), Some(951_868_800.0));
        assert_eq!(
            parse_time("2024-05-01T08:00:01.5+02:00"),
            Some(1_714_543_201.5)
        );
        assert_eq!(parse_time("yesterday"), None);
    }

    #[test]
    fn haversine_of_a_degree_of_latitude() {
        let d = haversine_m(45.0, 7.0, 46.0, 7.0);
        assert!((d - EARTH_RADIUS_M * std::f64::consts::PI / 180.0).abs() < 1e-6);
    }

    #[test]
    fn the_smoother_recovers_a_straight_line_exactly() {
        let z: Vec<Option<f64>> = (0..50).map(|k| Some(3.0 + 2.0 * k as f64)).collect();
        let dx = vec![1.0; 50];
        for (k, (x, rate)) in rts(&z, &dx, 0.5, 9.0).into_iter().enumerate() {
            // Exact but for the finite prior on the first rate (1e6 variance).
            assert!(
                (x - (3.0 + 2.0 * k as f64)).abs() < 1e-4 && (rate - 2.0).abs() < 1e-4,
                "{k}: {x} {rate}"
            );
        }
    }
}
