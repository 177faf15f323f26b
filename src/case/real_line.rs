//! Validation of the parts of a case that describe a line as built: unequal spans, end
//! conditions, point masses, local rail changes, support installation and tolerances, the
//! contact-surface irregularity, several pantographs, and the evaluation window in metres.
//! Kept apart from the validation of the paper's case so that each stays short.

use super::file::{
    EndsFile, EvaluationFile, HeightDistributionFile, InstallationFile, InteriorFile,
    IrregularityFile, LineFile, PointMassFile, SegmentFile, SupportsFile, TrailingFile,
};
use super::{
    each, finite, non_negative, positive, within, CaseError, Installation, InteriorDeflection,
    Irregularity, Line, LineEnds, Pantograph, PointMass, Rail, RailSegment,
};
use rand::{Rng, SeedableRng};
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};

/// Most point masses (and elements) a line may carry.
const MAX_FEATURES: usize = 200_000;
/// Largest support height offset or tolerance [m].
const MAX_HEIGHT: f64 = 0.1;
/// Largest irregularity amplitude [m].
const MAX_IRREGULARITY: f64 = 0.01;

pub(super) fn line(f: &LineFile) -> Result<Line, CaseError> {
    let elements_per_span = within("line.elements_per_span", f.elements_per_span, 1, 1000)?;
    let ends = match f.ends {
        EndsFile::Support => LineEnds::Support,
        EndsFile::Pinned => LineEnds::Pinned,
        EndsFile::Clamped => LineEnds::Clamped,
        EndsFile::Free => LineEnds::Free,
    };
    let interior_deflection = match f.interior_deflection {
        InteriorFile::Static => InteriorDeflection::Static,
        InteriorFile::Interpolated => InteriorDeflection::Interpolated,
    };
    let line = if f.span_lengths.is_empty() {
        let span_length = positive("line.span_length", f.span_length)?;
        let n_spans = within("line.n_spans", f.n_spans, 1, 10_000)?;
        Line {
            ends,
            interior_deflection,
            ..Line::uniform(span_length, n_spans, elements_per_span)
        }
    } else {
        let lengths = each("line.span_lengths", &f.span_lengths, positive)?;
        within("line.span_lengths", lengths.len() as i64, 1, 10_000).map_err(|_| {
            CaseError::range(
                "line.span_lengths",
                format!("{} entries", lengths.len()),
                "must list 1 to 10000 spans",
            )
        })?;
        Line {
            span_length: lengths.iter().sum::<f64>() / lengths.len() as f64,
            n_spans: lengths.len(),
            elements_per_span,
            span_lengths: lengths,
            ends,
            interior_deflection,
        }
    };
    if line.n_spans * line.elements_per_span > 200_000 {
        return Err(CaseError::range(
            "line.elements_per_span",
            line.elements_per_span,
            "n_spans × elements_per_span must be at most 200000",
        ));
    }
    if ends == LineEnds::Free && line.n_spans < 3 {
        return Err(CaseError::range(
            "line.ends",
            "\"free\"",
            "needs at least 3 spans (the end spans cantilever from the inner supports)",
        ));
    }
    Ok(line)
}

fn position(field: &str, x: f64, length: f64) -> Result<f64, CaseError> {
    let x = finite(field, x)?;
    if (0.0..=length).contains(&x) {
        Ok(x)
    } else {
        Err(CaseError::range(
            field,
            x,
            &format!("must be on the line, in [0, {length}] m"),
        ))
    }
}

pub(super) fn point_masses(
    list: &[PointMassFile],
    length: f64,
) -> Result<Vec<PointMass>, CaseError> {
    let mut out = Vec::new();
    for (i, p) in list.iter().enumerate() {
        let field = |k: &str| format!("rail.point_masses[{i}].{k}");
        let mass = positive(&field("mass"), p.mass)?;
        match (p.x, p.every) {
            (Some(x), None) => {
                for k in ["offset", "until"] {
                    let v = if k == "offset" { p.offset } else { p.until };
                    if let Some(v) = v {
                        return Err(CaseError::range(
                            field(k),
                            v,
                            "only allowed with `every` (a periodic row), not with `x`",
                        ));
                    }
                }
                out.push(PointMass {
                    x: position(&field("x"), x, length)?,
                    mass,
                });
            }
            (None, Some(every)) => {
                let every = positive(&field("every"), every)?;
                let offset = position(&field("offset"), p.offset.unwrap_or(0.0), length)?;
                let until = match p.until {
                    Some(u) => position(&field("until"), u, length)?,
                    None => length,
                };
                if until < offset {
                    return Err(CaseError::range(
                        field("until"),
                        until,
                        &format!("must be >= offset = {offset} m"),
                    ));
                }
                let count = ((until - offset) / every + 1e-9).floor() + 1.0;
                if count > MAX_FEATURES as f64 {
                    return Err(CaseError::range(
                        field("every"),
                        every,
                        &format!("gives {count:.0} masses; at most {MAX_FEATURES}"),
                    ));
                }
                // Positions as offset + k · every (a product: no drift along a long line).
                out.extend((0..count as usize).map(|k| PointMass {
                    x: (offset + k as f64 * every).min(until),
                    mass,
                }));
            }
            (Some(_), Some(every)) => {
                return Err(CaseError::range(
                    field("every"),
                    every,
                    "give either `x` (one mass) or `every` (a periodic row), not both",
                ))
            }
            (None, None) => {
                return Err(CaseError::range(
                    field("x"),
                    "(missing)",
                    "give `x` [m] (one mass) or `every` [m] with `offset` (a periodic row)",
                ))
            }
        }
    }
    if out.len() > MAX_FEATURES {
        return Err(CaseError::range(
            "rail.point_masses",
            format!("{} masses", out.len()),
            &format!("at most {MAX_FEATURES}"),
        ));
    }
    out.sort_by(|a, b| a.x.total_cmp(&b.x));
    Ok(out)
}

pub(super) fn segments(
    list: &[SegmentFile],
    rail: &Rail,
    length: f64,
) -> Result<Vec<RailSegment>, CaseError> {
    let mut out: Vec<(usize, RailSegment)> = Vec::new();
    for (i, s) in list.iter().enumerate() {
        let field = |k: &str| format!("rail.segments[{i}].{k}");
        let from = position(&field("from"), s.from, length)?;
        let to = position(&field("to"), s.to, length)?;
        if to <= from {
            return Err(CaseError::range(
                field("to"),
                to,
                &format!("must be > from = {from} m"),
            ));
        }
        let opt = |k: &str, v: Option<f64>, base: f64, check: fn(&str, f64) -> _| match v {
            Some(v) => check(&field(k), v),
            None => Ok(base),
        };
        out.push((
            i,
            RailSegment {
                from,
                to,
                axial_stiffness: opt(
                    "axial_stiffness",
                    s.axial_stiffness,
                    rail.axial_stiffness,
                    positive,
                )?,
                bending_stiffness: opt(
                    "bending_stiffness",
                    s.bending_stiffness,
                    rail.bending_stiffness,
                    positive,
                )?,
                shear_stiffness: opt(
                    "shear_stiffness",
                    s.shear_stiffness,
                    rail.shear_stiffness,
                    positive,
                )?,
                mass_per_length: opt(
                    "mass_per_length",
                    s.mass_per_length,
                    rail.mass_per_length,
                    positive,
                )?,
                rotary_inertia: opt(
                    "rotary_inertia",
                    s.rotary_inertia,
                    rail.rotary_inertia,
                    non_negative,
                )?,
            },
        ));
    }
    out.sort_by(|a, b| a.1.from.total_cmp(&b.1.from));
    for w in out.windows(2) {
        if w[1].1.from < w[0].1.to {
            return Err(CaseError::range(
                format!("rail.segments[{}].from", w[1].0),
                w[1].1.from,
                &format!(
                    "overlaps rail.segments[{}] = [{}, {}) m: segments must not overlap",
                    w[0].0, w[0].1.from, w[0].1.to
                ),
            ));
        }
    }
    Ok(out.into_iter().map(|(_, s)| s).collect())
}

/// The standard normal draw of Box–Muller (rand 0.8 without rand_distr has none); two uniforms
/// per draw, so every support's value depends only on the seed and its index.
fn standard_normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = 1.0 - rng.gen::<f64>(); // (0, 1]
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

pub(super) fn installation(s: &SupportsFile, line: &Line) -> Result<Installation, CaseError> {
    let n = line.n_spans + 1;
    let mut offsets = if s.height_offsets.is_empty() {
        vec![0.0; n]
    } else if s.height_offsets.len() != n {
        return Err(CaseError::range(
            "supports.height_offsets",
            format!("{} values", s.height_offsets.len()),
            &format!("must have one value per support (n_spans + 1 = {n}) or none"),
        ));
    } else {
        let bounded = |field: &str, v: f64| {
            let v = finite(field, v)?;
            if v.abs() < MAX_HEIGHT {
                Ok(v)
            } else {
                Err(CaseError::range(field, v, "must be in (-0.1, 0.1) m"))
            }
        };
        s.height_offsets
            .iter()
            .enumerate()
            .map(|(i, &v)| bounded(&format!("supports.height_offsets[{i}]"), v))
            .collect::<Result<Vec<_>, _>>()?
    };
    if !line.ends.has_end_supports() {
        for i in [0, n - 1] {
            if offsets[i] != 0.0 {
                return Err(CaseError::range(
                    format!("supports.height_offsets[{i}]"),
                    offsets[i],
                    "must be 0: the end condition replaces the end supports",
                ));
            }
        }
    }
    let tolerance = non_negative("supports.height_tolerance", s.height_tolerance)?;
    if tolerance >= MAX_HEIGHT {
        return Err(CaseError::range(
            "supports.height_tolerance",
            tolerance,
            "must be in [0, 0.1) m",
        ));
    }
    let seed = within("supports.height_seed", s.height_seed, 0, i64::MAX)? as u64;
    if tolerance > 0.0 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        for (i, d) in offsets.iter_mut().enumerate() {
            let draw = match s.height_distribution {
                HeightDistributionFile::Normal => tolerance * standard_normal(&mut rng),
                HeightDistributionFile::Uniform => {
                    let u1: f64 = rng.gen();
                    let _: f64 = rng.gen();
                    tolerance * (2.0 * u1 - 1.0)
                }
            };
            let removed = !line.ends.has_end_supports() && (i == 0 || i == n - 1);
            if !removed {
                *d += draw;
            }
        }
    }
    Ok(Installation {
        levelled: s.installation == InstallationFile::Levelled,
        height_offsets: offsets,
    })
}

pub(super) fn irregularity(
    f: &IrregularityFile,
    base_dir: Option<&Path>,
    length: f64,
) -> Result<Irregularity, CaseError> {
    let amplitude = |field: &str, v: f64| {
        let v = non_negative(field, v)?;
        if v <= MAX_IRREGULARITY {
            Ok(v)
        } else {
            Err(CaseError::range(field, v, "must be in [0, 0.01] m"))
        }
    };
    let wear_depth = amplitude("irregularity.wear_depth", f.wear_depth)?;
    let wear_wavelength = positive("irregularity.wear_wavelength", f.wear_wavelength)?;
    // The reference case has no harmonics, so the factor-1e8 check (check_magnitudes) does not
    // see their wavelengths: they get the scale of the reference wear wavelength instead (a
    // subnormal wavelength made 2πx/λ infinite, then a NaN force reported as a blow-up).
    let reference = super::reference_table()["irregularity"]["wear_wavelength"]
        .as_float()
        .expect("the reference case has a wear wavelength");
    let (shortest, longest) = (
        reference / super::MAGNITUDE_FACTOR,
        reference * super::MAGNITUDE_FACTOR,
    );
    let wavelength = |field: &str, v: f64| {
        let v = positive(field, v)?;
        if (shortest..=longest).contains(&v) {
            Ok(v)
        } else {
            Err(CaseError::range(
                field,
                v,
                &format!(
                    "must be within a factor {:e} of the reference irregularity.wear_wavelength \
{reference} m (from {shortest:e} to {longest:e} m)",
                    super::MAGNITUDE_FACTOR
                ),
            ))
        }
    };
    let harmonics = f
        .harmonics
        .iter()
        .enumerate()
        .map(|(i, h)| {
            let field = |k: &str| format!("irregularity.harmonics[{i}].{k}");
            Ok((
                amplitude(&field("amplitude"), h.amplitude)?,
                wavelength(&field("wavelength"), h.wavelength)?,
                finite(&field("phase"), h.phase)?,
            ))
        })
        .collect::<Result<Vec<_>, CaseError>>()?;
    let profile = if f.profile.is_empty() {
        None
    } else {
        Some(read_profile(&f.profile, base_dir, length)?)
    };
    Ok(Irregularity {
        wear_depth,
        wear_wavelength,
        harmonics,
        profile,
    })
}

/// A measured profile: positions \[m\] (increasing) and heights \[m\].
type Profile = (Vec<f64>, Vec<f64>);

/// The file a profile `name` names: relative to the case file's folder `base_dir` when
/// there is one (docs/model.md), else to the working folder.
pub(super) fn profile_path(name: &str, base_dir: Option<&Path>) -> PathBuf {
    match base_dir {
        Some(dir) => dir.join(name),
        None => PathBuf::from(name),
    }
}

fn read_profile(name: &str, base_dir: Option<&Path>, length: f64) -> Result<Profile, CaseError> {
    const FIELD: &str = "irregularity.profile";
    let path = profile_path(name, base_dir);
    let bad = |what: String| CaseError::range(FIELD, format!("{name:?}"), &what);
    let bytes = std::fs::File::open(&path)
        .and_then(|file| crate::fsio::read_capped(file, crate::fsio::MAX_MEASURED_FILE_BYTES))
        .map_err(|e| bad(format!("cannot read {}: {e}", path.display())))?;
    // A study builds the case of each of its jobs (and again to run it), re-reading the same
    // file; a survey of a few 10 000 points takes milliseconds to parse, about what the time
    // loop spends in a tenth of a second. The profiles parsed last are kept by the 64-bit hash
    // of their bytes (not the file's metadata, which need not change when the file does).
    static PROFILES: Memo<(u64, Profile)> = Memo::new();
    let key = hash_of(|h| bytes.hash(h));
    let (xs, hs) = match PROFILES.find(|(k, _)| *k == key, |e| e.1.clone()) {
        Some(profile) => profile,
        None => {
            let profile = parse_profile(&bytes, &bad)?;
            PROFILES.insert((key, profile.clone()));
            profile
        }
    };
    if xs.len() < 2 || xs[0] > 0.0 || xs[xs.len() - 1] < length {
        return Err(bad(format!(
            "must cover the whole line [0, {length}] m with at least 2 points (covers [{}, {}] m)",
            xs.first().copied().unwrap_or(f64::NAN),
            xs.last().copied().unwrap_or(f64::NAN)
        )));
    }
    Ok((xs, hs))
}

/// The 64-bit hash (SipHash, fixed keys) of what `feed` writes.
fn hash_of(feed: impl FnOnce(&mut std::collections::hash_map::DefaultHasher)) -> u64 {
    let mut hasher = std::collections::hash_map::DefaultHasher::new();
    feed(&mut hasher);
    hasher.finish()
}

/// A small most-recent-last memo shared by the threads of a study (a `Vec` under a mutex:
/// a handful of entries, looked up once per case build; no crate needed for that).
struct Memo<T> {
    entries: std::sync::Mutex<Vec<T>>,
}

impl<T> Memo<T> {
    const ENTRIES: usize = 16;

    const fn new() -> Self {
        Memo {
            entries: std::sync::Mutex::new(Vec::new()),
        }
    }

    fn find<R>(&self, matches: impl Fn(&T) -> bool, read: impl Fn(&T) -> R) -> Option<R> {
        let entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
        entries.iter().find(|e| matches(e)).map(read)
    }

    fn insert(&self, entry: T) {
        let mut entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
        if entries.len() == Self::ENTRIES {
            entries.remove(0);
        }
        entries.push(entry);
    }
}

fn parse_profile(bytes: &[u8], bad: &dyn Fn(String) -> CaseError) -> Result<Profile, CaseError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let (mut xs, mut hs) = (Vec::new(), Vec::new());
    for (row, record) in reader.records().enumerate() {
        let line_no = row + 2;
        let record = record.map_err(|e| bad(format!("line {line_no}: {e}")))?;
        if record.len() != 2 {
            let first_line = bytes.split(|&b| b == b'\n').next().unwrap_or_default();
            return Err(bad(format!(
                "line {line_no}: expected 2 columns (x [m], height [m]), found {}{}",
                record.len(),
                crate::fsio::csv_separator_hint(&String::from_utf8_lossy(first_line))
            )));
        }
        let num = |k: usize| -> Result<f64, CaseError> {
            let v: f64 = record[k]
                .parse()
                .map_err(|_| bad(format!("line {line_no}: {:?} is not a number", &record[k])))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(bad(format!("line {line_no}: {v} is not a finite number")))
            }
        };
        let (x, h) = (num(0)?, num(1)?);
        if h.abs() > MAX_IRREGULARITY {
            return Err(bad(format!(
                "line {line_no}: height {h} m outside [-0.01, 0.01] m"
            )));
        }
        if let Some(&prev) = xs.last() {
            if x <= prev {
                return Err(bad(format!(
                    "line {line_no}: x = {x} m does not increase (previous {prev} m); sort the profile"
                )));
            }
        }
        xs.push(x);
        hs.push(h);
    }
    Ok((xs, hs))
}

/// A measured profile as the time loop sees it at one speed (docs/model.md, "Contact-surface
/// irregularity"): the RMS height \[m\] that its content shorter than two steps of travel
/// aliases into the filter's band, and the RMS height of its own content in the band.
#[derive(Debug, Clone, Copy)]
pub(super) struct ProfileAliasing {
    pub aliased_m: f64,
    pub band_m: f64,
}

/// Estimates [`ProfileAliasing`] for the contact point sampling the profile every `step_m` of
/// travel over `[0, length]` from `start_m` on (`0 ≤ start_m < step_m`: where the pantograph
/// starts, modulo the step), with a band of wavenumbers up to `band_per_m` (cycles per m, the
/// filter cut-off over the speed).
///
/// The time loop reads the profile at the points `start_m + n·step_m`. The mean of the profile over each
/// step, `B_n`, has the same content in the band (to `1 − (π f_c Δt)²/6`, 1.6e-4 at 100 steps
/// per cut-off period) but almost none of the aliases: the mean over a step has zeros at the
/// wavenumbers `m / step_m` that alias to zero, and within a band's width of them it keeps
/// ≤ `f_c Δt / m` of the amplitude. So the band's content of `A_n − B_n`, with `A_n` the
/// point values, is what aliasing adds. Both are Hann-windowed (the ends of a profile need not
/// match) and summed over the band from the second wavenumber of the record on (the first two
/// hold the window's leakage of the mean). The means are exact integrals of the linear
/// interpolation. Written here because it needs only one real FFT per speed; the signal
/// layer's Welch estimator averages segments and would blur a band this narrow.
pub(super) fn profile_aliasing(
    xs: &[f64],
    hs: &[f64],
    length: f64,
    step_m: f64,
    band_per_m: f64,
    start_m: f64,
) -> ProfileAliasing {
    // A study's jobs share the profile and mostly the length and the step, and each job's
    // case is built (checking every speed) before the study and again to run it: the memo
    // makes that one estimate per speed, length and start. The estimate is a function of the
    // key (a 64-bit hash of the profile's values and the four numbers' bits), so a hit is
    // exactly what a computation would give.
    static ESTIMATES: Memo<([u64; 5], ProfileAliasing)> = Memo::new();
    let profile = hash_of(|h| {
        xs.len().hash(h);
        xs.iter().chain(hs).for_each(|v| v.to_bits().hash(h));
    });
    let key = [
        profile,
        length.to_bits(),
        step_m.to_bits(),
        band_per_m.to_bits(),
        start_m.to_bits(),
    ];
    if let Some(hit) = ESTIMATES.find(|(k, _)| *k == key, |e| e.1) {
        return hit;
    }
    let estimate = estimate_aliasing(xs, hs, length, step_m, band_per_m, start_m);
    ESTIMATES.insert((key, estimate));
    estimate
}

fn estimate_aliasing(
    xs: &[f64],
    hs: &[f64],
    length: f64,
    step_m: f64,
    band_per_m: f64,
    start_m: f64,
) -> ProfileAliasing {
    // ∫ r from xs[0] to each knot.
    let mut knots = Vec::with_capacity(xs.len());
    knots.push(0.0);
    for j in 1..xs.len() {
        knots.push(knots[j - 1] + 0.5 * (hs[j] + hs[j - 1]) * (xs[j] - xs[j - 1]));
    }
    // The knot interval of `x`, walking forward from `j` (the points only increase).
    let segment = |j: &mut usize, x: f64| {
        while *j + 1 < xs.len() - 1 && xs[*j + 1] <= x {
            *j += 1;
        }
        let d = x - xs[*j];
        (d, (hs[*j + 1] - hs[*j]) / (xs[*j + 1] - xs[*j]))
    };
    let (mut at_point, mut at_edge) = (0, 0);
    let mut integral = |x: f64| {
        let (d, slope) = segment(&mut at_edge, x);
        knots[at_edge] + d * (hs[at_edge] + 0.5 * slope * d)
    };
    // The points whose step lies inside the profile (it covers [0, length]).
    let first = ((xs[0] + 0.5 * step_m - start_m) / step_m).ceil().max(0.0) as usize;
    let last = ((length.min(xs[xs.len() - 1] - 0.5 * step_m) - start_m) / step_m).floor() as usize;
    let n = (last + 1).saturating_sub(first);
    if n < 16 {
        return ProfileAliasing {
            aliased_m: 0.0,
            band_m: 0.0,
        };
    }
    let size = n.next_power_of_two();
    let fft = realfft::RealFftPlanner::<f64>::new().plan_fft_forward(size);
    let (mut point, mut mean) = (fft.make_input_vec(), fft.make_input_vec());
    let mut lower = integral(start_m + (first as f64 - 0.5) * step_m);
    for k in 0..n {
        let x = start_m + (first + k) as f64 * step_m;
        let upper = integral(x + 0.5 * step_m);
        let (d, slope) = segment(&mut at_point, x);
        point[k] = hs[at_point] + slope * d;
        mean[k] = (upper - lower) / step_m;
        lower = upper;
    }
    for k in 0..n {
        point[k] -= mean[k];
    }
    let hann: Vec<f64> = (0..n)
        .map(|k| 0.5 * (1.0 - (std::f64::consts::TAU * k as f64 / (n - 1) as f64).cos()))
        .collect();
    for signal in [&mut point[..n], &mut mean[..n]] {
        let average = signal.iter().sum::<f64>() / n as f64;
        for (v, w) in signal.iter_mut().zip(&hann) {
            *v = (*v - average) * w;
        }
    }
    let window_power = hann.iter().map(|w| w * w).sum::<f64>() / n as f64;
    // Bins 2..=top: wavenumbers j / (size · step) up to the band's edge.
    let top = ((band_per_m * size as f64 * step_m).floor() as usize).min(size / 2);
    let band_rms = |signal: &mut Vec<f64>| {
        let mut spectrum = fft.make_output_vec();
        fft.process(signal, &mut spectrum)
            .expect("buffers made by the plan");
        let sum: f64 = spectrum
            .get(2..=top)
            .unwrap_or(&[])
            .iter()
            .map(|c| c.norm_sqr())
            .sum();
        // Parseval, one-sided: RMS² = 2 Σ|X_j|² / (size · n · mean w²).
        (2.0 * sum / (size as f64 * n as f64 * window_power)).sqrt()
    };
    ProfileAliasing {
        aliased_m: band_rms(&mut point),
        band_m: band_rms(&mut mean),
    }
}

/// The linear interpolation of a profile at `x` (the end segments extended beyond its ends).
pub(super) fn interpolate(xs: &[f64], hs: &[f64], x: f64) -> f64 {
    let i = xs.partition_point(|&p| p <= x).clamp(1, xs.len() - 1);
    let t = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
    hs[i - 1] + t * (hs[i] - hs[i - 1])
}

pub(super) fn trailing(
    list: &[TrailingFile],
    leading: &Pantograph,
    length: f64,
) -> Result<Vec<Pantograph>, CaseError> {
    // The time loop keeps its per-pantograph state in fixed arrays (no allocation per step).
    const MAX_TRAILING: usize = crate::solver::interaction::MAX_PANTOGRAPHS - 1;
    if list.len() > MAX_TRAILING {
        return Err(CaseError::range(
            "pantograph.trailing",
            format!("{} pantographs", list.len()),
            &format!(
                "at most {MAX_TRAILING} (a train of at most {} pantographs)",
                MAX_TRAILING + 1
            ),
        ));
    }
    let mut previous = 0.0;
    list.iter()
        .enumerate()
        .map(|(i, t)| {
            let field = |k: &str| format!("pantograph.trailing[{i}].{k}");
            let distance = positive(&field("distance"), t.distance)?;
            if distance <= previous || distance >= length {
                return Err(CaseError::range(
                    field("distance"),
                    distance,
                    &format!(
                        "must be > {previous} m (the pantograph before) and < the line length {length} m"
                    ),
                ));
            }
            previous = distance;
            let masses = match &t.masses {
                Some(m) => each(&field("masses"), m, positive)?,
                None => leading.masses.clone(),
            };
            let n = masses.len();
            if !(1..=4).contains(&n) {
                return Err(CaseError::range(
                    field("masses"),
                    format!("{masses:?}"),
                    "must list 1 to 4 masses",
                ));
            }
            let chain = |k: &str, v: &Option<Vec<f64>>, base: &[f64], check| {
                let v = match v {
                    Some(v) => each(&field(k), v, check)?,
                    None => base.to_vec(),
                };
                if v.len() != n {
                    return Err(CaseError::range(
                        field(k),
                        format!("{} values", v.len()),
                        &format!("must have one value per mass ({n})"),
                    ));
                }
                Ok(v)
            };
            Ok(Pantograph {
                stiffnesses: chain("stiffnesses", &t.stiffnesses, &leading.stiffnesses, positive)?,
                dampings: chain("dampings", &t.dampings, &leading.dampings, non_negative)?,
                masses,
                static_force: match t.static_force {
                    Some(f) => positive(&field("static_force"), f)?,
                    None => leading.static_force,
                },
                static_force_reference: leading.static_force_reference,
                distance,
            })
        })
        .collect()
}

/// The evaluation window `[from, to)` [m]: from `from_m`/`to_m` when given, else spans
/// `first_span..=last_span`.
pub(super) fn window(
    e: &EvaluationFile,
    line: &Line,
    spans: (usize, usize),
) -> Result<(f64, f64), CaseError> {
    let supports = line.support_positions();
    let length = supports[line.n_spans];
    match (e.from_m, e.to_m) {
        (None, None) => Ok((supports[spans.0 - 1], supports[spans.1])),
        (Some(a), Some(b)) => {
            let a = position("evaluation.from_m", a, length)?;
            let b = position("evaluation.to_m", b, length)?;
            if b <= a {
                return Err(CaseError::range(
                    "evaluation.to_m",
                    b,
                    &format!("must be > evaluation.from_m = {a} m"),
                ));
            }
            Ok((a, b))
        }
        (Some(_), None) => Err(CaseError::range(
            "evaluation.to_m",
            "(missing)",
            "give evaluation.from_m and evaluation.to_m together",
        )),
        (None, Some(_)) => Err(CaseError::range(
            "evaluation.from_m",
            "(missing)",
            "give evaluation.from_m and evaluation.to_m together",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    /// A sinusoid of amplitude `a` and wavelength `wavelength` on knots `spacing` apart over
    /// `[0, length]`.
    fn sine(a: f64, wavelength: f64, spacing: f64, length: f64) -> (Vec<f64>, Vec<f64>) {
        let n = (length / spacing).ceil() as usize + 1;
        let xs: Vec<f64> = (0..n).map(|i| i as f64 * spacing).collect();
        let hs = xs
            .iter()
            .map(|x| a * (TAU * x / wavelength).sin())
            .collect();
        (xs, hs)
    }

    /// A profile exported with ';' and decimal commas is refused saying why; with commas,
    /// the same values parse.
    #[test]
    fn a_profile_separated_by_semicolons_is_refused_saying_why() {
        let bad = |what: String| CaseError::range("irregularity.profile", "p.csv", &what);
        let e = parse_profile(b"x_m;height_m\n0;0\n100;0,0001\n", &bad).unwrap_err();
        assert!(e.to_string().contains("separated by ';'"), "{e}");
        let e = parse_profile(b"x_m\theight_m\n0\t0\n", &bad).unwrap_err();
        assert!(e.to_string().contains("separated by tabs"), "{e}");
        let e = parse_profile(b"x_m,height_m\n0,0,1\n", &bad).unwrap_err();
        assert!(!e.to_string().contains("separated by"), "{e}");
        let (xs, hs) = parse_profile(b"x_m,height_m\n0,0\n100,0.0001\n", &bad).unwrap();
        assert_eq!((xs, hs), (vec![0.0, 100.0], vec![0.0, 1e-4]));
    }

    /// A feature shorter than a step aliases according to where the grid falls on it: 50 µm
    /// spikes 4 mm wide at every support (8 m, 480 steps of 16.7 mm at 120 km/h and 0.5 ms)
    /// on a 10 µm long wave. A grid through the spikes' tops reads an impulse train of
    /// ≈ 0.88 × 50 µm every 480 points; one half a step away misses them and reads only what
    /// the step means hold of them (0.12 × 50 µm, equal and opposite). The first is far over
    /// the bounds, the second under them.
    #[test]
    fn a_feature_shorter_than_a_step_aliases_by_where_the_grid_falls() {
        let (length, step, band) = (240.0, 120.0 / 3.6 * 5e-4, 20.0 / (120.0 / 3.6));
        let xs: Vec<f64> = (0..=120_000).map(|i| i as f64 * 0.002).collect();
        let hs: Vec<f64> = (0..=120_000usize)
            .map(|i| {
                let spike = if i % 4000 == 0 { 5e-5 } else { 0.0 };
                spike + 1.5e-5 * (TAU * xs[i] / 37.0).sin()
            })
            .collect();
        let on = profile_aliasing(&xs, &hs, length, step, band, 0.0);
        let off = profile_aliasing(&xs, &hs, length, step, band, 0.5 * step);
        // An impulse train `a` every 480 points: in the band (wavenumbers to 0.6 per m) its
        // harmonics 1–4 of 1/8 m, each of amplitude 2a/480, RMS `a √8 / 480`. The step means
        // hold the triangle's area over a step, 0.002 × 50 µm / 16.7 mm = 0.12 × 50 µm, in one
        // step (on) or half in each of two (off).
        let train = |a: f64| a * 8f64.sqrt() / 480.0;
        for (r, expected) in [(on, train(0.88 * 5e-5)), (off, train(0.12 * 5e-5))] {
            assert!(
                (r.aliased_m / expected - 1.0).abs() < 0.01,
                "{r:?} against {expected}"
            );
            assert!(
                (r.band_m / (1.5e-5 / 2f64.sqrt()) - 1.0).abs() < 0.01,
                "{r:?}"
            );
        }
        let refused = |r: ProfileAliasing| {
            r.aliased_m > crate::case::PROFILE_ALIAS_FLOOR_M
                && r.aliased_m > crate::case::PROFILE_ALIAS_RELATIVE * r.band_m
        };
        assert!(refused(on) && !refused(off), "{on:?} {off:?}");
    }

    /// Against the closed form of sampling a sinusoid: a 16.8 mm wave read every 16.67 mm
    /// (120 km/h, 0.5 ms) is a 2.1 m wave of the same amplitude, inside the 20 Hz band
    /// (wavelengths over 1.67 m), less what the mean over a step keeps of it,
    /// `sinc(π s/λ)` = 0.0079; the linear interpolation on 0.5 mm knots keeps 0.9971 of it
    /// (the mean of the hat function's response). A long wave is all band and no alias.
    #[test]
    fn aliasing_of_a_sampled_sinusoid_matches_its_closed_form() {
        let (length, step, band) = (240.0, 120.0 / 3.6 * 5e-4, 20.0 / (120.0 / 3.6));
        let a = 1e-4;
        let (xs, hs) = sine(a, 0.0168, 5e-4, length);
        let r = profile_aliasing(&xs, &hs, length, step, band, 0.0);
        let x = std::f64::consts::PI * step / 0.0168;
        let interpolation = 1.0 - (std::f64::consts::PI * 5e-4 / 0.0168).powi(2) / 3.0;
        let expected = a / 2f64.sqrt() * interpolation * (1.0 - x.sin() / x);
        assert!(
            (r.aliased_m / expected - 1.0).abs() < 0.01,
            "{} against {expected}",
            r.aliased_m
        );
        assert!(r.band_m < 0.01 * a, "{}", r.band_m);

        // The memo gives what a computation gives.
        let again = profile_aliasing(&xs, &hs, length, step, band, 0.0);
        let direct = estimate_aliasing(&xs, &hs, length, step, band, 0.0);
        for (a, b) in [(again, r), (direct, r)] {
            assert_eq!(a.aliased_m.to_bits(), b.aliased_m.to_bits());
            assert_eq!(a.band_m.to_bits(), b.band_m.to_bits());
        }

        let (xs, hs) = sine(5e-4, 8.0, 0.01, length);
        let r = profile_aliasing(&xs, &hs, length, step, band, 0.0);
        assert!(
            (r.band_m / (5e-4 / 2f64.sqrt()) - 1.0).abs() < 0.01,
            "{r:?}"
        );
        assert!(r.aliased_m < 1e-4 * r.band_m, "{r:?}");
    }
}
