//! `rocs modes`: natural frequencies next to the span-passing frequency and its harmonics.

use super::CaseArgs;
use anyhow::Result;
use clap::Args;
use rocs::output::table::Table;
use rocs::output::write_json;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(
    after_help = "How to read it: the pantograph passes a support every L/v seconds, so the \
rail is excited at the span-passing frequency v/L and its harmonics. The table shows where those \
fall against the rail's modes; it computes frequencies only. Whether the contact force \
fluctuates more near a coincidence is for `rocs simulate` (or a sweep over the speed) to show."
)]
pub struct ModesArgs {
    #[command(flatten)]
    case: CaseArgs,
    /// Speeds [km/h], comma-separated; default: simulation.speeds_kmh of the case.
    #[arg(long, value_delimiter = ',', value_name = "KMH")]
    speed: Vec<f64>,
    /// Number of rail bending modes to list, from 1 to the number the rail has (two per node:
    /// 602 on the reference line; at most 10000).
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u16).range(1..=10000))]
    count: u16,
    /// Harmonics of v/L to list (v/L itself is the first), 1 to 20.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u8).range(1..=20))]
    harmonics: u8,
    /// Also write everything as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

fn join(f: &[f64]) -> String {
    f.iter()
        .map(|x| format!("{x:.3}"))
        .collect::<Vec<_>>()
        .join(", ")
}

pub fn run(args: &ModesArgs) -> Result<()> {
    let case = args.case.build(&args.speed)?;
    if let Some(path) = &args.json {
        rocs::fsio::check_output_file("--json", path)?;
    }
    let m =
        rocs::modes::analyse_listing(&case, usize::from(args.harmonics), usize::from(args.count))?;
    outln!("Rail on its supports ({}):", case.line.spans_text());
    outln!(
        "  closed-form markers: one span pinned–pinned f = π/(2L²)·√(EI/ρA) = {:.3} Hz; \
         rigid span bouncing on one support f = √(k_s/(ρA·L + m_s))/2π = {:.3} Hz",
        m.span_pinned_pinned,
        m.span_bounce
    );
    // analyse_listing refused a count beyond the rail's modes.
    let shown = &m.rail_bending[..usize::from(args.count)];
    outln!("  first {} bending modes [Hz]:", shown.len());
    for chunk in shown.chunks(10) {
        outln!(
            "    {}",
            chunk
                .iter()
                .map(|f| format!("{f:7.3}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    let periodic = &m.span_periodic;
    outln!(
        "  span-periodic modes (every span alike: what a load passing each span drives) [Hz]: {}",
        join(&periodic[..periodic.len().min(4)])
    );
    outln!(
        "  first axial modes [Hz]: {} (axial motion does not couple to the vertical contact)",
        join(&m.rail_axial)
    );
    outln!(
        "Pantograph: free {} Hz; panhead on a rigid rail (k_c) {} Hz\n",
        join(&m.pantograph_free),
        join(&m.pantograph_in_contact)
    );
    let mut header = vec!["speed [km/h]".to_string(), "v/L [Hz]".to_string()];
    header.extend((2..=usize::from(args.harmonics)).map(|k| format!("{k}·v/L [Hz]")));
    header.push("nearest rail mode to v/L [Hz]".into());
    if let Some(p) = periodic.first() {
        header.push(format!("v/L ÷ f_periodic ({p:.3} Hz)"));
    }
    let mut t = Table::new(&header.iter().map(String::as_str).collect::<Vec<_>>());
    for s in &m.speeds {
        // v/L, then its harmonics from the second: the header's columns whatever the count.
        let mut row = vec![format!("{}", s.speed_kmh), format!("{:.3}", s.span_passing)];
        row.extend(s.harmonics.iter().skip(1).map(|h| format!("{h:.3}")));
        row.push(s.nearest_bending.map_or("-".into(), |f| format!("{f:.3}")));
        if let Some(p) = periodic.first() {
            row.push(format!("{:.3}", s.span_passing / p));
        }
        t.push(row);
    }
    out!("{}", t.render());
    if let Some((n, lo, hi)) = m.first_band() {
        let coincidences: Vec<String> = m
            .coincidences
            .iter()
            .map(|c| {
                format!(
                    "{:.0} km/h ({}·v/L = {:.2} Hz)",
                    c.speed_kmh, c.harmonic, c.mode
                )
            })
            .collect();
        outln!(
            "\nThe first band of rail modes ({n} modes, about one per span) spans {lo:.3}–{hi:.3} Hz. \
             A harmonic of v/L equals a span-periodic mode at {}: frequency coincidences, where the \
             passing of the supports drives those modes at their natural frequency. This command \
             computes frequencies only; simulate those speeds to see what the contact force does there.",
            if coincidences.is_empty() { "no speed from 30 to 400 km/h".to_string() } else { coincidences.join(", ") }
        );
    }
    if let Some(path) = &args.json {
        write_json(path, &m)?;
    }
    Ok(())
}
