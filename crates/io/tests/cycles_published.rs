//! Every bundled cycle against the published figures in data/cycles/SOURCES.md.

use tractive_io::cycles;

/// (name, official distance km, distance tolerance %, official max speed km/h,
/// our trapezoid distance km as listed in SOURCES.md).
/// The distance tolerance is 0.5 % (the SOURCES.md verdict criterion) except where
/// the published figure is rounded more coarsely: SC03's 3.6 mi is EPA's
/// rounding to 0.1 mi (+-0.05 mi = 1.4 %); JC08 is a single unverified source
/// (-0.14 %, within 0.5 %).
const PUBLISHED: &[(&str, f64, f64, f64, f64)] = &[
    ("udds", 11.99, 0.5, 91.25, 11.9902),
    ("ftp75", 17.77, 0.5, 91.25, 17.7694),
    ("hwfet", 16.51, 0.5, 96.4, 16.5065),
    ("us06", 12.89, 0.5, 129.2, 12.8876),
    ("sc03", 5.79, 1.4, 88.2, 5.7606),
    ("nycc", 1.9, 0.5, 44.6, 1.8984),
    ("la92", 15.8, 0.5, 108.1, 15.7974),
    ("hd_udds", 8.93, 0.5, 93.3, 8.9351),
    ("ece15", 1.013, 0.5, 50.0, 1.0146),
    ("eudc", 6.955, 0.5, 120.0, 6.9549),
    ("nedc", 11.007, 0.5, 120.0, 11.0132),
    ("wltc_class1", 11.43, 0.5, 64.4, 11.4277),
    ("wltc_class2", 22.65, 0.5, 123.1, 22.6491),
    ("wltc_class3a", 23.19, 0.5, 131.3, 23.1936),
    ("wltc_class3b", 23.27, 0.5, 131.3, 23.2663),
    ("jc08", 8.171, 0.5, 81.6, 8.1594),
    ("jp10_15", 4.16, 0.5, 70.0, 4.1654),
    ("artemis_urban", 4.87, 0.5, 57.7, 4.8698),
    ("artemis_rural", 17.27, 0.5, 111.5, 17.2725),
    ("artemis_motorway130", 28.74, 0.5, 131.8, 28.7358),
    ("artemis_motorway150", 29.55, 0.5, 150.4, 29.5450),
    ("cltc_p", 14.48, 0.5, 114.0, 14.4797),
];

#[test]
fn every_bundled_cycle_is_checked() {
    let bundled: Vec<&str> = cycles::bundled_names().collect();
    assert_eq!(bundled.len(), 22);
    for name in &bundled {
        assert!(
            PUBLISHED.iter().any(|p| p.0 == *name),
            "{name} has no published figures here"
        );
    }
}

#[test]
fn distance_and_max_speed_match_published_values() {
    for &(name, km, tol_pct, vmax, trap_km) in PUBLISHED {
        let s = cycles::bundled(name).unwrap().stats();
        let dev = 100.0 * (s.distance_km - km) / km;
        assert!(
            dev.abs() <= tol_pct,
            "{name}: {:.4} km vs published {km} km ({dev:+.3} %)",
            s.distance_km
        );
        // The same integration as SOURCES.md's trapezoid column, to its 4 decimals.
        assert!(
            (s.distance_km - trap_km).abs() < 0.6e-4,
            "{name}: {:.5} km vs {trap_km}",
            s.distance_km
        );
        // Published maxima are given to 0.1 km/h (0.01 for UDDS/FTP).
        assert!(
            (s.max_speed_kmh - vmax).abs() <= 0.051,
            "{name}: max {:.3} km/h vs {vmax}",
            s.max_speed_kmh
        );
    }
}

#[test]
fn udds_statistics() {
    let s = cycles::bundled("UDDS").unwrap().stats();
    assert_eq!(s.duration_s, 1369.0);
    assert!((s.mean_speed_kmh - 31.53).abs() < 0.01);
    // The 17 stops usually quoted for the UDDS (the final stop included).
    assert_eq!(s.stops, 17);
    assert!(
        s.idle_share_pct > 15.0 && s.idle_share_pct < 20.0,
        "{}",
        s.idle_share_pct
    );
    assert!(s.max_acceleration_mps2 > 1.4 && s.max_acceleration_mps2 < 1.6);
}
