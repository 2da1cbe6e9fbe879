//! Figures of a real run, drawn both ways: every figure renders, axes carry
//! their units, and the PNG is a real picture of the right size.

use tractive_plot::figure::Body;
use tractive_plot::{load, render, run, Page};

/// A real run of the teaching-bench EV on ECE-15, written and read back as
/// `tractive run --out` and `tractive plot` do.
fn bench_run() -> run::RunData {
    let sc = tractive_io::load_str(
        "<test>",
        "cycle = \"ece15\"\n[vehicle]\npreset = \"bench_light_ev\"\n",
        std::path::Path::new("."),
        &Default::default(),
    )
    .unwrap();
    let result = sc.run().unwrap();
    // One directory per call: the tests run in parallel.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir =
        std::env::temp_dir().join(format!("tractive-plot-test-{}-{call}", std::process::id()));
    let mut set = tractive_io::output::OutputDir::create(&dir, &Default::default()).unwrap();
    tractive_io::output::write_run(
        &mut set,
        &result.summary,
        result.timeseries.as_ref(),
        &sc.vehicle.motor,
    )
    .unwrap();
    set.commit().unwrap();
    let data = load::run_dir(&dir).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    data
}

fn decode(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(bytes);
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn every_run_figure_renders_with_units_on_its_axes() {
    let data = bench_run();
    assert!(data.motor_map.is_some(), "the motor map is read back");
    let figures = run::figures(&data);
    let names: Vec<&str> = figures.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "speed",
            "battery",
            "motor",
            "motor_map",
            "energy_flow",
            "energy_sankey"
        ]
    );
    for fig in &figures {
        let svg = render::svg(fig, &Page::DEFAULT).unwrap();
        assert!(svg.starts_with("<svg"), "{}", fig.name);
        let labels: Vec<String> = match &fig.body {
            Body::Panels { x_label, panels } => std::iter::once(x_label.clone())
                .chain(panels.iter().map(|p| p.y_label.clone()))
                .collect(),
            Body::Map(m) => vec![m.x_label.clone(), m.y_label.clone(), m.z_label.clone()],
            Body::Flow(f) => vec![f.value_label.clone()],
            Body::Sankey(_) => vec![],
            Body::Bars { panels, .. } => panels.iter().map(|p| p.y_label.clone()).collect(),
        };
        for label in labels {
            // Every axis name carries a unit in parentheses, and the SVG shows it.
            assert!(label.ends_with(')') && label.contains(" ("), "{label}");
            let escaped = label.replace('&', "&amp;");
            assert!(
                svg.contains(&escaped),
                "{}: no `{label}` in the SVG",
                fig.name
            );
        }
        if let Body::Map(m) = &fig.body {
            // Iso-efficiency lines, labelled with their level.
            let finite: Vec<f64> =
                m.z.iter()
                    .flatten()
                    .copied()
                    .filter(|v| v.is_finite())
                    .collect();
            let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            // (The lines start from the map's tenth percentile, as its colours do.)
            let levels = tractive_plot::figure::iso_levels(lo, hi);
            assert!(!levels.is_empty());
            // A label inside the map, left of its colour bar (whose ticks
            // are numbers too, at the right 120 px).
            let in_map = levels.iter().any(|l| {
                svg.match_indices(&format!(">\n{l}\n</text>"))
                    .any(|(at, _)| {
                        let start = svg[..at].rfind("<text x=\"").unwrap() + 9;
                        let x: f64 = svg[start..].split('"').next().unwrap().parse().unwrap();
                        x < 1100.0 - 120.0
                    })
            });
            assert!(in_map, "no iso-efficiency label of {levels:?}");
        }
        let png = render::png(fig, &Page::DEFAULT).unwrap();
        let (w, h, rgb) = decode(&png);
        assert_eq!((w, h), render::size(fig, 1100), "{}", fig.name);
        // A drawn figure, not a blank page: lines, text and fills cover a few
        // per cent of it at least, and more than one colour is used.
        let inked = rgb.chunks(3).filter(|p| p != &[255, 255, 255]).count();
        let share = inked as f64 / (w * h) as f64;
        assert!(
            share > 0.02,
            "{}: only {:.1} % inked",
            fig.name,
            100.0 * share
        );
        let coloured = rgb
            .chunks(3)
            .filter(|p| p[0].abs_diff(p[1]) > 40 || p[1].abs_diff(p[2]) > 40)
            .count();
        assert!(coloured > 500, "{}: no colour", fig.name);
    }
}

#[test]
fn png_text_uses_the_embedded_font() {
    // The same figure with and without a title differs in the title band:
    // text is drawn, even on a machine without system fonts.
    let data = bench_run();
    let mut fig = run::energy_flow(&data).unwrap();
    let with = decode(&render::png(&fig, &Page::DEFAULT).unwrap()).2;
    fig.title.clear();
    let without = decode(&render::png(&fig, &Page::DEFAULT).unwrap()).2;
    let band = (render::size(&fig, 1100).0 * 3 * 30) as usize;
    assert_ne!(with[..band], without[..band]);
}

#[test]
fn the_operating_points_are_the_runs_motor_steps() {
    let data = bench_run();
    let fig = run::figures(&data)
        .into_iter()
        .find(|f| f.name == "motor_map")
        .unwrap();
    let Body::Map(m) = fig.body else { panic!() };
    let speed = &data.columns["motor_speed_rpm"];
    let torque = &data.columns["motor_torque_nm"];
    let moving = (1..speed.len())
        .filter(|&k| speed[k] != 0.0 || torque[k] != 0.0)
        .count();
    assert_eq!(m.points.x.len(), moving);
    // Every operating point lies inside the drawn envelope (the engine keeps
    // the motor inside it), up to the envelope's sampling between its points.
    for (&w, &t) in m.points.x.iter().zip(&m.points.y) {
        let k = m.upper.partition_point(|p| p.0 < w).min(m.upper.len() - 1);
        assert!(
            t <= m.upper[k].1 * 1.01 + 1e-9,
            "({w}, {t}) above the envelope"
        );
        assert!(
            t >= m.lower[k].1 * 1.01 - 1e-9,
            "({w}, {t}) below the envelope"
        );
    }
}

/// Report-grade output: 16 cm at 300 dpi is a 1890-pixel-wide PNG that says
/// so in its header, laid out 605 px wide so its text keeps its size; the
/// PDF is a vector page of the layout's size in points; out-of-range sizes
/// are refused by name.
#[test]
fn a_page_size_and_dpi_give_the_png_and_pdf_asked_for() {
    let data = bench_run();
    let fig = run::figures(&data).into_iter().next().unwrap();
    let page = Page::new(Some(16.0), Some(300.0)).unwrap();
    assert_eq!(page.width_px, 605);
    let png = render::png(&fig, &page).unwrap();
    let (w, h, rgb) = decode(&png);
    let (lw, lh) = render::size(&fig, 605);
    assert_eq!(
        (w, h),
        (
            (lw as f64 * 3.125).round() as u32,
            (lh as f64 * 3.125).round() as u32
        )
    );
    // Within the layout's whole pixel: 0.5 px at 96 per inch is 0.013 cm.
    assert!((w as f64 / 300.0 * 2.54 - 16.0).abs() < 0.014);
    assert!(rgb.chunks(3).filter(|p| p != &[255, 255, 255]).count() > (w * h / 50) as usize);
    let info = png::Decoder::new(png.as_slice())
        .read_info()
        .unwrap()
        .info()
        .clone();
    let dims = info.pixel_dims.unwrap();
    assert_eq!(dims.xppu, (300.0f64 / 0.0254).round() as u32);
    let pdf = render::pdf(&fig, &page).unwrap();
    assert!(pdf.starts_with(b"%PDF-"));
    // The page: 605 px at 96 per inch is 453.75 pt wide.
    let text = String::from_utf8_lossy(&pdf);
    assert!(text.contains("453.75"), "no 453.75 pt page width");
    for bad in [Page::new(Some(1.0), None), Page::new(None, Some(1e6))] {
        let e = bad.unwrap_err().to_string();
        assert!(e.contains("allowed"), "{e}");
    }
}
