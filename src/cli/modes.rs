//! `rocs modes`: natural frequencies next to the span-passing frequency and its harmonics.

use super::CaseArgs;
use anyhow::Result;
use clap::Args;
use rocs::assembly::{pantograph_structure, RailModel};
use rocs::output::table::Table;
use rocs::output::write_json;
use rocs::solver::modal::{self, ModeKind};
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(
    after_help = "How to read it: the pantograph passes a support every L/v seconds, so the \
rail is excited at the span-passing frequency v/L and its harmonics. When one of them falls in \
the band of the rail's first bending modes (the rail bouncing on its supports, span by span), \
the contact force fluctuates strongly. Raising the speed moves v/L up towards that band."
)]
pub struct ModesArgs {
    #[command(flatten)]
    case: CaseArgs,
    /// Speeds [km/h], comma-separated; default: simulation.speeds_kmh of the case.
    #[arg(long, value_delimiter = ',', value_name = "KMH")]
    speed: Vec<f64>,
    /// Number of rail bending modes to list.
    #[arg(long, default_value_t = 40)]
    count: usize,
    /// Harmonics of v/L to list.
    #[arg(long, default_value_t = 4)]
    harmonics: usize,
    /// Also write everything as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

pub fn run(args: &ModesArgs) -> Result<()> {
    let case = args.case.build(&args.speed)?;
    let rail = RailModel::from_case(&case);
    let modes = modal::rail_modes(&rail)?;
    let bending: Vec<f64> = modes
        .iter()
        .filter(|m| m.kind == ModeKind::Bending)
        .map(|m| m.frequency_hz)
        .collect();
    let axial: Vec<f64> = modes
        .iter()
        .filter(|m| m.kind == ModeKind::Axial)
        .map(|m| m.frequency_hz)
        .take(3)
        .collect();
    let periodic = modal::span_periodic_frequencies(&case)?;
    let pantograph = pantograph_structure(&case.pantograph);
    let pan_free = modal::pantograph_frequencies(&pantograph, None)?;
    let pan_contact = modal::pantograph_frequencies(&pantograph, Some(case.contact_stiffness))?;

    let l = case.line.span_length;
    let r = &case.rail;
    let pinned =
        std::f64::consts::PI / (2.0 * l * l) * (r.bending_stiffness / r.mass_per_length).sqrt();
    let s = case.supports[case.supports.len() / 2];
    let bounce =
        (s.stiffness / (r.mass_per_length * l + s.mass)).sqrt() / (2.0 * std::f64::consts::PI);

    println!(
        "Rail on its supports ({} spans × {l} m):",
        case.line.n_spans
    );
    println!(
        "  closed-form markers: one span pinned–pinned f = π/(2L²)·√(EI/ρA) = {pinned:.3} Hz; \
         rigid span bouncing on one support f = √(k_s/(ρA·L + m_s))/2π = {bounce:.3} Hz"
    );
    let shown = &bending[..args.count.min(bending.len())];
    println!("  first {} bending modes [Hz]:", shown.len());
    for chunk in shown.chunks(10) {
        println!(
            "    {}",
            chunk
                .iter()
                .map(|f| format!("{f:7.3}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    println!(
        "  span-periodic modes (every span alike: what a load passing each span drives) [Hz]: {}",
        join(&periodic[..periodic.len().min(4)])
    );
    println!(
        "  first axial modes [Hz]: {} (axial motion does not couple to the vertical contact)",
        axial
            .iter()
            .map(|f| format!("{f:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "Pantograph: free {} Hz; panhead on a rigid rail (k_c) {} Hz\n",
        join(&pan_free),
        join(&pan_contact)
    );

    let mut header = vec!["speed [km/h]".to_string(), "v/L [Hz]".to_string()];
    header.extend((2..=args.harmonics).map(|k| format!("{k}·v/L [Hz]")));
    header.push("nearest rail mode to v/L [Hz]".into());
    header.push(format!("v/L ÷ f_periodic ({:.3} Hz)", periodic[0]));
    let mut t = Table::new(&header.iter().map(String::as_str).collect::<Vec<_>>());
    let mut speeds_json = Vec::new();
    for &v in &case.simulation.speeds_kmh {
        let f = v / 3.6 / l;
        let harmonics: Vec<f64> = (1..=args.harmonics).map(|k| k as f64 * f).collect();
        let nearest = bending
            .iter()
            .copied()
            .min_by(|a, b| (a - f).abs().total_cmp(&(b - f).abs()))
            .unwrap_or(f64::NAN);
        let mut row = vec![format!("{v}")];
        row.extend(harmonics.iter().map(|h| format!("{h:.3}")));
        row.push(format!("{nearest:.3}"));
        row.push(format!("{:.3}", f / periodic[0]));
        t.push(row);
        speeds_json.push(serde_json::json!({
            "speed_kmh": v, "span_passing_frequency_Hz": f, "harmonics_Hz": harmonics,
            "nearest_rail_bending_mode_Hz": nearest,
        }));
    }
    print!("{}", t.render());
    let (lo, hi) = (
        bending[0],
        bending[(case.line.n_spans).min(bending.len()) - 1],
    );
    // Resonance of the span passing with the span-periodic modes: k·v/L = f.
    let resonance: Vec<String> = periodic
        .iter()
        .take(2)
        .flat_map(|&f| (1..=3).map(move |k| (f, k)))
        .map(|(f, k)| (f * l / k as f64 * 3.6, f, k))
        .filter(|(v, _, _)| (30.0..=400.0).contains(v))
        .map(|(v, f, k)| format!("{v:.0} km/h ({k}·v/L = {f:.2} Hz)"))
        .collect();
    println!(
        "\nThe first band of rail modes ({} modes, about one per span) spans {lo:.3}–{hi:.3} Hz. \
         Passing the supports drives the span-periodic modes; they are in resonance at {}. \
         σ rises steeply as the speed approaches these.",
        case.line.n_spans.min(bending.len()),
        resonance.join(", ")
    );
    if let Some(path) = &args.json {
        write_json(
            path,
            &serde_json::json!({
                "rail_bending_modes_Hz": bending,
                "rail_axial_modes_Hz": axial,
                "span_pinned_pinned_Hz": pinned,
                "span_bounce_Hz": bounce,
                "span_periodic_modes_Hz": periodic,
                "pantograph_free_Hz": pan_free,
                "pantograph_in_contact_Hz": pan_contact,
                "speeds": speeds_json,
            }),
        )?;
    }
    Ok(())
}

fn join(f: &[f64]) -> String {
    f.iter()
        .map(|x| format!("{x:.3}"))
        .collect::<Vec<_>>()
        .join(", ")
}
