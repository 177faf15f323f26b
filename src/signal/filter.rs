//! Zero-phase Butterworth low-pass filter, matching SciPy to rounding.
//!
//! # Why
//!
//! Contact-force statistics (EN 50317, EN 50318) are evaluated on a low-pass
//! filtered force, typically at 20 Hz. A causal filter delays the signal and
//! shifts force peaks along the rail; running the filter forwards and then
//! backwards (`filtfilt`) cancels the phase exactly, so peaks stay where the
//! pantograph was. The module reproduces `scipy.signal.butter` +
//! `scipy.signal.sosfiltfilt` (defaults included) rather than a textbook
//! variant, so results can be checked number for number against that widely
//! used tool chain: same pole placement, same pairing into second-order
//! sections, same edge padding and initial conditions.
//!
//! Note that the forward–backward pass squares the magnitude response:
//! `|H_ff(f)| = |H(f)|²`. At `cutoff_hz` a single pass is −3.01 dB, so the
//! zero-phase result is −6.02 dB there, and the roll-off is that of a filter
//! of twice the order.
//!
//! # Design (`LowPass::butterworth`, = `butter(N, fc, fs=fs, output='sos')`)
//!
//! 1. Analog prototype (cut-off 1 rad/s), no zeros, unit gain, poles
//!    `p_m = −exp(iπ m / 2N)` for `m = −N+1, −N+3, …, N−1` (Butterworth 1930).
//! 2. Pre-warping: with the normalised frequency `W = fc / (fs/2)` and SciPy's
//!    normalised rate `f' = 2`, the analog cut-off is
//!    `Ω = 2 f' tan(π W / f') = 4 tan(π fc / fs)`, so that the digital filter
//!    is −3 dB exactly at `fc` (Oppenheim & Schafer 2010, §7.2).
//! 3. Frequency scaling: `p ← Ω p`, `k ← Ω^N`.
//! 4. Bilinear transform `z = (2f' + s) / (2f' − s)`: poles
//!    `(4 + p)/(4 − p)`, `N` zeros at `z = −1` (Nyquist), gain
//!    `k ← k · Re(1 / ∏(4 − p))`.
//! 5. `zpk2sos` with SciPy's default `pairing='nearest'`: for odd `N` a pole
//!    and a zero at the origin are added; poles are taken closest-to-the-unit-
//!    circle first and placed in the *last* section, each paired with the
//!    nearest remaining zero(s); the overall gain goes into the first
//!    section. Each section is `[b0, b1, b2, 1, a1, a2]`, meaning
//!    `H_s(z) = (b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)`.
//!
//! # Filtering (`LowPass::filtfilt`, = `sosfiltfilt(sos, x)`)
//!
//! * Pad length `padlen = 3 · ntaps`, with
//!   `ntaps = 2·n_sections + 1 − min(#{b2 = 0}, #{a2 = 0})`. The signal must
//!   be strictly longer than `padlen`.
//! * Odd extension at both ends (`padtype='odd'`): `2·x[0] − x[padlen..=1]` in
//!   front, `2·x[n−1] − x[n−2..=n−1−padlen]` behind, which keeps value and
//!   slope continuous at the ends.
//! * Initial state of each section: the steady-state step response
//!   (`sosfilt_zi`, Gustafsson 1996), scaled by the first sample of the
//!   sequence being filtered, so a signal that starts at a constant level
//!   starts without a transient.
//! * Each section runs in transposed direct form II:
//!   `y = b0 x + s0; s0 ← b1 x − a1 y + s1; s1 ← b2 x − a2 y`.
//! * Forward pass, backward pass (initial state scaled by the last forward
//!   output), then the padding is removed.
//!
//! # References
//!
//! * S. Butterworth, "On the theory of filter amplifiers", *Wireless
//!   Engineer* 7 (1930) 536–541.
//! * A. V. Oppenheim, R. W. Schafer, *Discrete-Time Signal Processing*, 3rd
//!   ed., Pearson 2010, §7.2 (bilinear transform and pre-warping).
//! * F. Gustafsson, "Determining the initial states in forward-backward
//!   filtering", *IEEE Trans. Signal Processing* 44(4) (1996) 988–992.
//! * SciPy 1.17 `scipy/signal/_filter_design.py` (`butter`, `iirfilter`,
//!   `buttap`, `lp2lp_zpk`, `bilinear_zpk`, `zpk2sos`) and
//!   `scipy/signal/_signaltools.py` (`sosfiltfilt`, `sosfilt_zi`,
//!   `lfilter_zi`, `odd_ext`).
//! * EN 50318:2018, *Railway applications – Current collection systems –
//!   Validation of simulation of the dynamic interaction between pantograph
//!   and overhead contact line*; EN 50317:2012 (measurement).

use std::f64::consts::PI;

/// Highest supported filter order.
///
/// Orders above 8 gain nothing for contact-force evaluation and are where
/// SOS design starts to need care near `fs/2`; the SciPy comparison covers
/// `1..=MAX_ORDER`.
pub const MAX_ORDER: usize = 8;

/// Failure to design a filter or to filter a signal.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FilterError {
    /// Occurs when the filter order is 0 or greater than [`MAX_ORDER`].
    #[error("filter order = {order} is out of range: allowed 1..={max}", max = MAX_ORDER)]
    InvalidOrder {
        /// Requested order.
        order: usize,
    },
    /// Occurs when the sample rate is not finite or not strictly positive.
    #[error("sample_rate_hz = {sample_rate_hz} is invalid: must be finite and > 0")]
    InvalidSampleRate {
        /// Requested sample rate \[Hz\].
        sample_rate_hz: f64,
    },
    /// Occurs when the cut-off frequency is not finite or not strictly between
    /// 0 and the Nyquist frequency `sample_rate_hz / 2`.
    #[error("cutoff_hz = {cutoff_hz} is out of range: must be finite and in (0, {nyquist_hz}) (Nyquist = sample_rate_hz / 2)")]
    InvalidCutoff {
        /// Requested cut-off frequency \[Hz\].
        cutoff_hz: f64,
        /// Nyquist frequency of the requested sample rate \[Hz\].
        nyquist_hz: f64,
    },
    /// Occurs when the signal has no more samples than the edge padding
    /// (`len <= padlen`); SciPy's `sosfiltfilt` rejects these too.
    #[error("signal length = {len} is too short: filtfilt pads {padlen} samples at each end and needs at least {min_len} samples")]
    SignalTooShort {
        /// Number of samples supplied.
        len: usize,
        /// Edge padding of this filter, see [`LowPass::padlen`].
        padlen: usize,
        /// Smallest accepted length, `padlen + 1`.
        min_len: usize,
    },
    /// Occurs when a signal sample is NaN or infinite (it would spread over
    /// the whole output through the recursion and the backward pass).
    #[error("signal[{index}] = {value} is not finite")]
    NonFiniteSample {
        /// Index of the first offending sample.
        index: usize,
        /// Its value, in the unit of the signal.
        value: f64,
    },
}

/// A digital low-pass filter as a cascade of second-order sections.
///
/// Built by [`LowPass::butterworth`]; applied with zero phase by
/// [`LowPass::filtfilt`].
#[derive(Debug, Clone, PartialEq)]
pub struct LowPass {
    /// Second-order sections in SciPy layout `[b0, b1, b2, a0 = 1, a1, a2]`,
    /// applied first to last; dimensionless.
    sections: Vec<[f64; 6]>,
}

impl LowPass {
    /// Designs a digital Butterworth low-pass filter, identical (to rounding)
    /// to `scipy.signal.butter(order, cutoff_hz, btype='low',
    /// fs=sample_rate_hz, output='sos')`.
    ///
    /// * `order`: filter order `N` of one pass; `1..=8`. There are
    ///   `ceil(N/2)` sections.
    /// * `cutoff_hz`: −3 dB frequency of one pass \[Hz\]; `0 < cutoff_hz <
    ///   sample_rate_hz / 2`.
    /// * `sample_rate_hz`: sampling rate of the signals to filter \[Hz\];
    ///   finite, `> 0`.
    ///
    /// See the module documentation for the design steps.
    pub fn butterworth(
        order: usize,
        cutoff_hz: f64,
        sample_rate_hz: f64,
    ) -> Result<LowPass, FilterError> {
        if order == 0 || order > MAX_ORDER {
            return Err(FilterError::InvalidOrder { order });
        }
        if !sample_rate_hz.is_finite() || sample_rate_hz <= 0.0 {
            return Err(FilterError::InvalidSampleRate { sample_rate_hz });
        }
        let nyquist_hz = sample_rate_hz / 2.0;
        // Same normalisation as SciPy's `iirfilter`: `Wn = Wn / (fs/2)`, then
        // `0 < Wn < 1`.
        let wn = cutoff_hz / nyquist_hz;
        if !(cutoff_hz.is_finite() && wn > 0.0 && wn < 1.0) {
            return Err(FilterError::InvalidCutoff {
                cutoff_hz,
                nyquist_hz,
            });
        }

        // `buttap`: p = -exp(1j*pi*m/(2N)). NumPy divides a complex number by
        // a real one as a multiplication by its reciprocal; do the same.
        let n = order as f64;
        let inv_2n = 1.0 / (2.0 * n);
        // `iirfilter` pre-warping with the normalised rate fs = 2.
        let fs = 2.0;
        let warped = 2.0 * fs * (PI * wn / fs).tan();
        // `lp2lp_zpk`, then `bilinear_zpk` with fs2 = 2 fs = 4.
        let fs2 = C::real(2.0 * fs);
        let mut prod = C::real(1.0);
        let mut poles = Vec::with_capacity(order + 1);
        for i in 0..order {
            let m = -n + 1.0 + 2.0 * i as f64;
            let theta = PI * m * inv_2n;
            let p = C::new(-theta.cos(), -theta.sin()).scale(warped);
            prod = prod.mul(fs2.sub(p));
            poles.push(fs2.add(p).div(fs2.sub(p)));
        }
        let k = warped.powf(n) * C::real(1.0).div(prod).re;
        let zeros = vec![C::real(-1.0); order];

        Ok(LowPass {
            sections: zpk2sos_nearest(zeros, poles, k),
        })
    }

    /// Second-order sections `[b0, b1, b2, 1, a1, a2]`, first applied first;
    /// the same array as SciPy's `output='sos'`.
    pub fn sections(&self) -> &[[f64; 6]] {
        &self.sections
    }

    /// Number of samples after which the filter's free response (what an initial state
    /// becomes with no input) has shrunk by at least `decay` (`0 < decay < 1`): `⌈ln decay /
    /// ln r⌉` for its largest pole modulus `r` (the roots of `z² + a1 z + a2` of every
    /// section). `None` if a pole is on or outside the unit circle (the filter never forgets).
    ///
    /// The backward pass of [`LowPass::filtfilt`] carries what follows a sample into it this
    /// way, so a record cut this many samples after a sample gives that sample's filtered value
    /// to within `decay` of the signal's size. For cascaded sections the decay is at worst a
    /// small polynomial factor slower, which a tiny `decay` covers.
    pub fn memory_samples(&self, decay: f64) -> Option<usize> {
        let r = self
            .sections
            .iter()
            .map(|s| {
                let (a1, a2) = (s[4], s[5]);
                let disc = a1 * a1 - 4.0 * a2;
                if disc < 0.0 {
                    a2.sqrt()
                } else {
                    let q = disc.sqrt();
                    ((-a1 + q) / 2.0).abs().max(((-a1 - q) / 2.0).abs())
                }
            })
            .fold(0.0f64, f64::max);
        (r < 1.0 && decay > 0.0 && decay < 1.0).then(|| {
            if r == 0.0 {
                1
            } else {
                (decay.ln() / r.ln()).ceil() as usize
            }
        })
    }

    /// Number of samples `filtfilt` adds at each end (SciPy's default
    /// `padlen`): `3 · (2·n_sections + 1 − min(#{b2 = 0}, #{a2 = 0}))`.
    ///
    /// Signals must be strictly longer than this. For a 4th-order filter it
    /// is 15 samples; for 3rd order, 12.
    pub fn padlen(&self) -> usize {
        let b2_zero = self.sections.iter().filter(|s| s[2] == 0.0).count();
        let a2_zero = self.sections.iter().filter(|s| s[5] == 0.0).count();
        3 * (2 * self.sections.len() + 1 - b2_zero.min(a2_zero))
    }

    /// Zero-phase filtering, identical (to rounding) to
    /// `scipy.signal.sosfiltfilt(sos, signal)` with its defaults
    /// (`padtype='odd'`, default `padlen`).
    ///
    /// Allocates the output; see [`LowPass::filtfilt_into`] to reuse a
    /// buffer.
    pub fn filtfilt(&self, signal: &[f64]) -> Result<Vec<f64>, FilterError> {
        let mut out = Vec::new();
        self.filtfilt_into(signal, &mut out)?;
        Ok(out)
    }

    /// As [`LowPass::filtfilt`], writing into `out`.
    ///
    /// `out` is cleared and ends with `signal.len()` samples. It doubles as
    /// the padded work buffer (`signal.len() + 2·padlen` samples), so a
    /// buffer reused across calls of equal length allocates only once. On
    /// error `out` is left unchanged.
    pub fn filtfilt_into(&self, signal: &[f64], out: &mut Vec<f64>) -> Result<(), FilterError> {
        let len = signal.len();
        let edge = self.padlen();
        if len <= edge {
            return Err(FilterError::SignalTooShort {
                len,
                padlen: edge,
                min_len: edge + 1,
            });
        }
        if let Some((index, &value)) = signal.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(FilterError::NonFiniteSample { index, value });
        }

        // Odd extension (`odd_ext`): point reflection about the end samples.
        let first = signal[0];
        let last = signal[len - 1];
        out.clear();
        out.reserve(len + 2 * edge);
        out.extend(signal[1..=edge].iter().rev().map(|&x| 2.0 * first - x));
        out.extend_from_slice(signal);
        out.extend(
            signal[len - 1 - edge..len - 1]
                .iter()
                .rev()
                .map(|&x| 2.0 * last - x),
        );

        // Sections are applied one after another over the whole buffer. Each
        // section sees exactly the input sequence it sees in SciPy's
        // sample-by-sample loop, so the arithmetic is the same.
        let x0 = out[0];
        self.for_each_section_with_zi(|section, zi| {
            run_section(section, [zi[0] * x0, zi[1] * x0], out.iter_mut());
        });
        let y0 = out[out.len() - 1];
        self.for_each_section_with_zi(|section, zi| {
            run_section(section, [zi[0] * y0, zi[1] * y0], out.iter_mut().rev());
        });

        out.copy_within(edge..edge + len, 0);
        out.truncate(len);
        Ok(())
    }

    /// Causal filtering, one forward pass as a measuring chain applies it, identical (to
    /// rounding) to `scipy.signal.sosfilt(sos, signal, zi=sosfilt_zi(sos) * signal[0])`: the
    /// filter starts in the steady state of the first sample, so a constant signal passes
    /// unchanged. It delays the signal (by about the group delay, ≈ 19 ms for 4th order at
    /// 20 Hz).
    pub fn causal(&self, signal: &[f64]) -> Result<Vec<f64>, FilterError> {
        if signal.is_empty() {
            return Err(FilterError::SignalTooShort {
                len: 0,
                padlen: 0,
                min_len: 1,
            });
        }
        if let Some((index, &value)) = signal.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(FilterError::NonFiniteSample { index, value });
        }
        let mut out = signal.to_vec();
        let x0 = signal[0];
        self.for_each_section_with_zi(|section, zi| {
            run_section(section, [zi[0] * x0, zi[1] * x0], out.iter_mut());
        });
        Ok(out)
    }

    /// Calls `f(section, zi)` for each section in order, where `zi` is the
    /// section's state for a unit step in steady state (`sosfilt_zi`): the
    /// section's own `lfilter_zi` times the DC gain `Σb/Σa` of all sections
    /// before it.
    fn for_each_section_with_zi(&self, mut f: impl FnMut(&[f64; 6], [f64; 2])) {
        let mut scale = 1.0;
        for section in &self.sections {
            let zi = lfilter_zi(section);
            f(section, [scale * zi[0], scale * zi[1]]);
            let [b0, b1, b2, a0, a1, a2] = *section;
            scale *= (b0 + b1 + b2) / (a0 + a1 + a2);
        }
    }
}

/// Runs one section in transposed direct form II over `samples` in place,
/// starting from `state`; the same update order as SciPy's `_sosfilt`.
fn run_section<'a>(
    section: &[f64; 6],
    mut state: [f64; 2],
    samples: impl Iterator<Item = &'a mut f64>,
) {
    let [b0, b1, b2, _, a1, a2] = *section;
    for x in samples {
        let u = *x;
        let y = b0 * u + state[0];
        state[0] = b1 * u - a1 * y + state[1];
        state[1] = b2 * u - a2 * y;
        *x = y;
    }
}

/// Steady-state state of one section for a unit step input (`lfilter_zi`).
///
/// Solves `(I − Aᵀ) zi = b[1..] − a[1..] b0`, with `A` the companion matrix
/// of `a` (Gustafsson 1996): `[[1 + a1, −1], [a2, 1]] zi = [b1 − a1 b0,
/// b2 − a2 b0]`. Solved by LU with partial pivoting like LAPACK `dgesv`,
/// which NumPy uses. `a0 = 1` holds for every section this module builds.
fn lfilter_zi(section: &[f64; 6]) -> [f64; 2] {
    let [b0, b1, b2, _, a1, a2] = *section;
    let mut m = [[1.0 + a1, -1.0], [a2, 1.0]];
    let mut rhs = [b1 - a1 * b0, b2 - a2 * b0];
    if m[1][0].abs() > m[0][0].abs() {
        m.swap(0, 1);
        rhs.swap(0, 1);
    }
    let l = m[1][0] * (1.0 / m[0][0]);
    let u11 = m[1][1] - l * m[0][1];
    let y1 = rhs[1] - l * rhs[0];
    let z1 = y1 / u11;
    let z0 = (rhs[0] - z1 * m[0][1]) / m[0][0];
    [z0, z1]
}

/// Minimal complex number, with NumPy's arithmetic (Smith's division with a
/// reciprocal scale factor) so that pole positions match SciPy's.
#[derive(Debug, Clone, Copy, PartialEq)]
struct C {
    re: f64,
    im: f64,
}

impl C {
    fn new(re: f64, im: f64) -> C {
        C { re, im }
    }

    fn real(re: f64) -> C {
        C { re, im: 0.0 }
    }

    fn is_real(self) -> bool {
        self.im == 0.0
    }

    fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }

    fn conj(self) -> C {
        C::new(self.re, -self.im)
    }

    fn neg(self) -> C {
        C::new(-self.re, -self.im)
    }

    fn scale(self, s: f64) -> C {
        C::new(self.re * s, self.im * s)
    }

    fn add(self, o: C) -> C {
        C::new(self.re + o.re, self.im + o.im)
    }

    fn sub(self, o: C) -> C {
        C::new(self.re - o.re, self.im - o.im)
    }

    fn mul(self, o: C) -> C {
        C::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }

    /// NumPy's complex division (`numpy/_core/src/umath/loops.c.src`).
    fn div(self, o: C) -> C {
        if o.re.abs() >= o.im.abs() {
            let rat = o.im / o.re;
            let scl = 1.0 / (o.re + o.im * rat);
            C::new(
                (self.re + self.im * rat) * scl,
                (self.im - self.re * rat) * scl,
            )
        } else {
            let rat = o.re / o.im;
            let scl = 1.0 / (o.im + o.re * rat);
            C::new(
                (self.re * rat + self.im) * scl,
                (self.im * rat - self.re) * scl,
            )
        }
    }
}

/// Port of SciPy's `zpk2sos(z, p, k, pairing='nearest')` for digital
/// filters. Returns sections ordered as SciPy does, gain in the first.
fn zpk2sos_nearest(mut z: Vec<C>, mut p: Vec<C>, k: f64) -> Vec<[f64; 6]> {
    if z.is_empty() && p.is_empty() {
        return vec![[k, 0.0, 0.0, 1.0, 0.0, 0.0]];
    }
    // Equal numbers of poles and zeros, padded at the origin; an odd count
    // gets one more pole-zero pair at the origin.
    let count = z.len().max(p.len());
    z.resize(count, C::real(0.0));
    p.resize(count, C::real(0.0));
    let n_sections = count.div_ceil(2);
    if count % 2 == 1 {
        z.push(C::real(0.0));
        p.push(C::real(0.0));
    }
    // One element per conjugate pair (positive imaginary part), then reals.
    let mut z = cplxreal(z);
    let mut p = cplxreal(p);

    let mut sos = vec![[0.0; 6]; n_sections];
    // "Worst" (closest to the unit circle) poles go into the last sections.
    for si in (0..n_sections).rev() {
        let p1 = take(&mut p, |v| idx_worst(v, |_| true));
        let reals_left = p.iter().filter(|c| c.is_real()).count();

        sos[si] = if p1.is_real() && reals_left == 0 {
            // Special case (1): last remaining real pole.
            let z1 = take(&mut z, |v| nearest_idx(v, p1, Which::Real));
            single_zpksos(&[z1, C::real(0.0)], &[p1, C::real(0.0)])
        } else if p.len() + 1 == z.len()
            && !p1.is_real()
            && reals_left == 1
            && z.iter().filter(|c| c.is_real()).count() == 1
        {
            // Special case (2): one real pole and one real zero left; this
            // complex pole must take a complex zero pair.
            let z1 = take(&mut z, |v| nearest_idx(v, p1, Which::Complex));
            single_zpksos(&[z1, z1.conj()], &[p1, p1.conj()])
        } else {
            let p2 = if p1.is_real() {
                take(&mut p, |v| idx_worst(v, |c| c.is_real()))
            } else {
                p1.conj()
            };
            if z.is_empty() {
                single_zpksos(&[], &[p1, p2])
            } else {
                let z1 = take(&mut z, |v| nearest_idx(v, p1, Which::Any));
                if !z1.is_real() {
                    single_zpksos(&[z1, z1.conj()], &[p1, p2])
                } else if z.is_empty() {
                    single_zpksos(&[z1], &[p1, p2])
                } else {
                    let z2 = take(&mut z, |v| nearest_idx(v, p1, Which::Real));
                    single_zpksos(&[z1, z2], &[p1, p2])
                }
            }
        };
    }
    for b in &mut sos[0][..3] {
        *b *= k;
    }
    sos
}

/// Removes and returns `v[pick(v)]`; the origin if that index is out of
/// range.
///
/// The pairing loop keeps as many zeros as poles and one section per two
/// poles, so `i` is always in range; this keeps the port free of panics
/// without relying on that argument.
fn take(v: &mut Vec<C>, pick: impl FnOnce(&[C]) -> usize) -> C {
    let i = pick(v);
    if i < v.len() {
        v.remove(i)
    } else {
        C::real(0.0)
    }
}

/// Index of the element closest to the unit circle, `argmin |1 − |p||`
/// (first on ties, like `numpy.argmin`), among those passing `keep`.
fn idx_worst(p: &[C], keep: impl Fn(&C) -> bool) -> usize {
    let mut best = 0;
    let mut best_d = f64::INFINITY;
    for (i, c) in p.iter().enumerate().filter(|(_, c)| keep(c)) {
        let d = (1.0 - c.abs()).abs();
        if d < best_d {
            best = i;
            best_d = d;
        }
    }
    best
}

/// Which kind of zero [`nearest_idx`] may return.
#[derive(Clone, Copy, PartialEq)]
enum Which {
    Real,
    Complex,
    Any,
}

/// SciPy's `_nearest_real_complex_idx`: index of the element of `from`
/// nearest to `to` that is of kind `which`. SciPy raises if there is none;
/// that cannot happen for Butterworth low-pass zeros (all real), and the
/// nearest element of any kind is returned instead.
fn nearest_idx(from: &[C], to: C, which: Which) -> usize {
    let mut order: Vec<usize> = (0..from.len()).collect();
    order.sort_by(|&i, &j| from[i].sub(to).abs().total_cmp(&from[j].sub(to).abs()));
    order
        .iter()
        .copied()
        .find(|&i| match which {
            Which::Any => true,
            Which::Real => from[i].is_real(),
            Which::Complex => !from[i].is_real(),
        })
        .or(order.first().copied())
        .unwrap_or(0)
}

/// SciPy's `_cplxreal`: complex elements (one per conjugate pair, positive
/// imaginary part, averaged with its partner), sorted by real part, then the
/// real elements (|im| ≤ 100 ε |z|) sorted by value.
fn cplxreal(mut z: Vec<C>) -> Vec<C> {
    let tol = 100.0 * f64::EPSILON;
    // Stable sort by real part, then |imag| (`np.lexsort`).
    z.sort_by(|a, b| {
        a.re.total_cmp(&b.re)
            .then(a.im.abs().total_cmp(&b.im.abs()))
    });
    let (real, cplx): (Vec<C>, Vec<C>) = z.into_iter().partition(|c| c.im.abs() <= tol * c.abs());
    let mut zp: Vec<C> = cplx.iter().copied().filter(|c| c.im > 0.0).collect();
    let mut zn: Vec<C> = cplx.iter().copied().filter(|c| c.im < 0.0).collect();
    // SciPy raises on unpaired complex values; Butterworth poles always pair.
    let pairs = zp.len().min(zn.len());
    zp.truncate(pairs);
    zn.truncate(pairs);
    // Within runs of (nearly) equal real part, order by |imag|.
    let mut start = 0;
    while start < zp.len() {
        let mut stop = start;
        while stop + 1 < zp.len() && zp[stop + 1].re - zp[stop].re <= tol * zp[stop].abs() {
            stop += 1;
        }
        if stop > start {
            for chunk in [&mut zp[start..=stop], &mut zn[start..=stop]] {
                chunk.sort_by(|a, b| a.im.abs().total_cmp(&b.im.abs()));
            }
        }
        start = stop + 1;
    }
    let mut out: Vec<C> = zp
        .iter()
        .zip(&zn)
        .map(|(a, b)| a.add(b.conj()).scale(0.5))
        .collect();
    out.extend(real.iter().map(|c| C::real(c.re)));
    out
}

/// SciPy's `_single_zpksos` with unit gain: one section from up to two
/// zeros and two poles, polynomials right-aligned in `[b0, b1, b2]` and
/// `[a0, a1, a2]`.
fn single_zpksos(z: &[C], p: &[C]) -> [f64; 6] {
    let mut sos = [0.0; 6];
    let b = poly(z);
    let a = poly(p);
    sos[3 - b.len()..3].copy_from_slice(&b);
    sos[6 - a.len()..6].copy_from_slice(&a);
    sos
}

/// Real coefficients of `∏(x − r)` for up to two roots (`numpy.poly`, by
/// repeated convolution with `[1, −r]`; the roots are real or a conjugate
/// pair, so the real part is the polynomial).
fn poly(roots: &[C]) -> Vec<f64> {
    let mut c = vec![C::real(1.0)];
    for &r in roots {
        let mut next = vec![C::real(0.0); c.len() + 1];
        for (i, &ci) in c.iter().enumerate() {
            next[i] = next[i].add(ci);
            next[i + 1] = next[i + 1].add(ci.mul(r.neg()));
        }
        c = next;
    }
    c.iter().map(|x| x.re).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use serde::Deserialize;

    const REFERENCE: &str = include_str!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/filter_butterworth.json"
    ));

    #[derive(Deserialize)]
    struct Reference {
        generated_by: String,
        scipy_version: String,
        filtfilt_cases: Vec<FiltfiltCase>,
        sos_cases: Vec<SosCase>,
    }

    #[derive(Deserialize)]
    struct SosCase {
        order: usize,
        cutoff_hz: f64,
        sample_rate_hz: f64,
        sos: Vec<[f64; 6]>,
    }

    #[derive(Deserialize)]
    struct FiltfiltCase {
        order: usize,
        cutoff_hz: f64,
        sample_rate_hz: f64,
        sos: Vec<[f64; 6]>,
        signal: Vec<f64>,
        sosfiltfilt: Vec<f64>,
    }

    fn reference() -> Reference {
        serde_json::from_str(REFERENCE).expect("reference JSON parses")
    }

    /// Largest relative coefficient difference, exact zeros required to match.
    fn max_rel_sos_diff(actual: &[[f64; 6]], expected: &[[f64; 6]]) -> f64 {
        assert_eq!(actual.len(), expected.len(), "number of sections");
        let mut worst: f64 = 0.0;
        for (sa, se) in actual.iter().zip(expected) {
            for (&a, &e) in sa.iter().zip(se) {
                assert_eq!(a == 0.0, e == 0.0, "zero pattern {sa:?} vs {se:?}");
                if e != 0.0 {
                    worst = worst.max((a - e).abs() / e.abs());
                }
            }
        }
        worst
    }

    #[derive(Deserialize)]
    struct CausalReference {
        generated_by: String,
        cases: Vec<CausalCase>,
    }

    #[derive(Deserialize)]
    struct CausalCase {
        order: usize,
        cutoff_hz: f64,
        sample_rate_hz: f64,
        signal: Vec<f64>,
        sosfilt: Vec<f64>,
    }

    #[test]
    fn causal_filter_matches_scipy_sosfilt_from_the_first_sample_steady_state() {
        let r: CausalReference = serde_json::from_str(include_str!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/reference/filter_causal.json"
        )))
        .unwrap();
        assert!(r
            .generated_by
            .starts_with("python3 tools/causal_filter_reference.py"));
        assert_eq!(r.cases.len(), 5);
        for c in &r.cases {
            let f = LowPass::butterworth(c.order, c.cutoff_hz, c.sample_rate_hz).unwrap();
            let y = f.causal(&c.signal).unwrap();
            let scale = c.sosfilt.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let worst = y
                .iter()
                .zip(&c.sosfilt)
                .map(|(a, b)| (a - b).abs() / scale)
                .fold(0.0, f64::max);
            assert!(worst < 1e-10, "order {}: {worst:e}", c.order);
        }
        // A constant passes unchanged (the start is the steady state).
        let f = LowPass::butterworth(4, 20.0, 1000.0).unwrap();
        for v in f.causal(&[110.0; 50]).unwrap() {
            assert!((v - 110.0).abs() < 1e-10);
        }
    }

    /// The memory of the filter from its poles in closed form: the analog Butterworth poles
    /// `s_k = ω_a e^{iπ(2k + N + 1)/(2N)}` at the pre-warped `ω_a = 2 f_s tan(π f_c / f_s)`,
    /// mapped by the bilinear transform `z = (2 f_s + s)/(2 f_s − s)`; and the free response of
    /// the filter does shrink that much in that many samples.
    #[test]
    fn memory_samples_follow_the_slowest_pole() {
        for (order, fc, fs) in [(4, 20.0, 2000.0), (2, 20.0, 1000.0), (5, 50.0, 4000.0)] {
            let n = order as f64;
            let wa = 2.0 * fs * (PI * fc / fs).tan();
            let r = (0..order)
                .map(|k| {
                    let theta = PI * (2.0 * k as f64 + n + 1.0) / (2.0 * n);
                    let s = C::new(wa * theta.cos(), wa * theta.sin());
                    let z = C::real(2.0 * fs).add(s).div(C::real(2.0 * fs).sub(s));
                    (z.re * z.re + z.im * z.im).sqrt()
                })
                .fold(0.0f64, f64::max);
            let f = LowPass::butterworth(order, fc, fs).unwrap();
            for decay in [1e-3f64, 1e-20] {
                let expected = (decay.ln() / r.ln()).ceil() as usize;
                let got = f.memory_samples(decay).unwrap();
                assert!(
                    got.abs_diff(expected) <= 1,
                    "{order} {fc} {fs}: {got} vs {expected}"
                );
            }
            // The impulse response (a free response after its first sample) has shrunk below
            // 1e-3 of its peak, to within the polynomial factor of the cascade, by then.
            let m = f.memory_samples(1e-3).unwrap();
            // From rest (the first sample is 0), a unit impulse at the second.
            let mut impulse = vec![0.0; 3 * m + 1];
            impulse[1] = 1.0;
            let h = &f.causal(&impulse).unwrap()[1..];
            let peak = h.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let late = h[m..].iter().fold(0.0f64, |a, v| a.max(v.abs()));
            assert!(late < 1e-3 * peak * 10.0, "{order}: {late:e} of {peak:e}");
            assert!(
                late > 1e-3 * peak / 1e3,
                "not absurdly long: {late:e} of {peak:e}"
            );
        }
        assert_eq!(
            LowPass::butterworth(4, 20.0, 2000.0)
                .unwrap()
                .memory_samples(1.5),
            None
        );
    }

    #[test]
    fn reference_file_names_its_generator() {
        let r = reference();
        assert_eq!(
            r.generated_by,
            "python3 tools/filter_reference.py — do not edit by hand"
        );
        assert!(!r.scipy_version.is_empty());
    }

    #[test]
    fn sections_match_scipy_butter_to_1e_12_relative() {
        let r = reference();
        let all = r
            .sos_cases
            .iter()
            .map(|c| (c.order, c.cutoff_hz, c.sample_rate_hz, &c.sos))
            .chain(
                r.filtfilt_cases
                    .iter()
                    .map(|c| (c.order, c.cutoff_hz, c.sample_rate_hz, &c.sos)),
            );
        let mut worst: f64 = 0.0;
        for (order, fc, fs, sos) in all {
            let f = LowPass::butterworth(order, fc, fs).unwrap();
            let d = max_rel_sos_diff(f.sections(), sos);
            assert!(
                d <= 1e-12,
                "order {order}, {fc} Hz, fs {fs} Hz: rel diff {d:e}"
            );
            worst = worst.max(d);
        }
        println!("max relative SOS deviation from SciPy: {worst:e}");
    }

    #[test]
    fn filtfilt_matches_scipy_sosfiltfilt_to_1e_9_absolute() {
        // Signals are ~50..250 N, so 1e-9 absolute is ~1e-11 relative.
        let mut worst: f64 = 0.0;
        for c in reference().filtfilt_cases {
            let f = LowPass::butterworth(c.order, c.cutoff_hz, c.sample_rate_hz).unwrap();
            let y = f.filtfilt(&c.signal).unwrap();
            assert_eq!(y.len(), c.sosfiltfilt.len());
            let d = y
                .iter()
                .zip(&c.sosfiltfilt)
                .map(|(a, e)| (a - e).abs())
                .fold(0.0, f64::max);
            let peak = c.sosfiltfilt.iter().map(|v| v.abs()).fold(0.0, f64::max);
            println!(
                "order {} {} Hz fs {} Hz: max |diff| {d:e} (relative to peak {:e})",
                c.order,
                c.cutoff_hz,
                c.sample_rate_hz,
                d / peak
            );
            assert!(d <= 1e-9, "order {}: {d:e}", c.order);
            worst = worst.max(d);
        }
        println!("max absolute filtfilt deviation from SciPy: {worst:e}");
    }

    #[test]
    fn filtfilt_into_reuses_the_buffer_and_equals_filtfilt() {
        let c = &reference().filtfilt_cases[0];
        let f = LowPass::butterworth(c.order, c.cutoff_hz, c.sample_rate_hz).unwrap();
        let mut out = vec![1.0; 3];
        f.filtfilt_into(&c.signal, &mut out).unwrap();
        let cap = out.capacity();
        f.filtfilt_into(&c.signal, &mut out).unwrap();
        assert_eq!(out.capacity(), cap);
        assert_eq!(out, f.filtfilt(&c.signal).unwrap());
    }

    #[test]
    fn constant_signal_passes_unchanged_for_every_order() {
        for order in 1..=MAX_ORDER {
            for (fc, fs) in [
                (20.0, 1000.0),
                (20.0, 2000.0),
                (5.0, 200.0),
                (400.0, 1000.0),
            ] {
                let f = LowPass::butterworth(order, fc, fs).unwrap();
                let x = vec![123.456; 500];
                for y in f.filtfilt(&x).unwrap() {
                    assert_relative_eq!(y, 123.456, max_relative = 1e-12);
                }
            }
        }
    }

    #[test]
    fn padlen_follows_scipy_rule_for_even_and_odd_orders() {
        let pad = |order| LowPass::butterworth(order, 20.0, 1000.0).unwrap().padlen();
        // Even: 3 (2 n_sections + 1); odd: the origin pole/zero saves a tap.
        assert_eq!(pad(1), 6);
        assert_eq!(pad(2), 9);
        assert_eq!(pad(3), 12);
        assert_eq!(pad(4), 15);
        assert_eq!(pad(8), 27);
    }

    #[test]
    fn shortest_accepted_signal_is_padlen_plus_one() {
        let f = LowPass::butterworth(4, 20.0, 1000.0).unwrap();
        assert!(f.filtfilt(&[1.0; 16]).is_ok());
        let err = f.filtfilt(&[1.0; 15]).unwrap_err();
        assert_eq!(
            err,
            FilterError::SignalTooShort {
                len: 15,
                padlen: 15,
                min_len: 16
            }
        );
        let msg = err.to_string();
        assert!(msg.contains("15") && msg.contains("16"), "{msg}");
        assert!(f.filtfilt(&[]).is_err());
    }

    #[test]
    fn non_finite_sample_is_rejected_with_its_index() {
        let f = LowPass::butterworth(2, 5.0, 200.0).unwrap();
        let mut x = vec![0.0; 100];
        x[42] = f64::NAN;
        match f.filtfilt(&x) {
            Err(FilterError::NonFiniteSample { index: 42, value }) => assert!(value.is_nan()),
            other => panic!("unexpected {other:?}"),
        }
        x[42] = f64::NEG_INFINITY;
        assert!(f
            .filtfilt(&x)
            .unwrap_err()
            .to_string()
            .contains("signal[42]"));
    }

    #[test]
    fn invalid_design_parameters_are_rejected() {
        use FilterError::*;
        assert_eq!(
            LowPass::butterworth(0, 20.0, 1000.0),
            Err(InvalidOrder { order: 0 })
        );
        assert_eq!(
            LowPass::butterworth(9, 20.0, 1000.0),
            Err(InvalidOrder { order: 9 })
        );
        for fs in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                LowPass::butterworth(4, 20.0, fs),
                Err(InvalidSampleRate { .. })
            ));
        }
        for fc in [0.0, -5.0, 500.0, 600.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                LowPass::butterworth(4, fc, 1000.0),
                Err(InvalidCutoff { nyquist_hz, .. }) if nyquist_hz == 500.0
            ));
        }
        let msg = LowPass::butterworth(4, 600.0, 1000.0)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("cutoff_hz = 600") && msg.contains("500"),
            "{msg}"
        );
        let msg = LowPass::butterworth(9, 20.0, 1000.0)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("order = 9") && msg.contains("1..=8"), "{msg}");
    }

    #[test]
    fn cutoff_is_minus_3_db_for_one_pass() {
        // |H(e^{iω})| at ω = 2π fc/fs from the sections, for every order.
        for order in 1..=MAX_ORDER {
            let f = LowPass::butterworth(order, 20.0, 1000.0).unwrap();
            let w = 2.0 * PI * 20.0 / 1000.0;
            let zinv = C::new(w.cos(), -w.sin());
            let mut h = C::real(1.0);
            for s in f.sections() {
                let num = C::real(s[0])
                    .add(zinv.scale(s[1]))
                    .add(zinv.mul(zinv).scale(s[2]));
                let den = C::real(s[3])
                    .add(zinv.scale(s[4]))
                    .add(zinv.mul(zinv).scale(s[5]));
                h = h.mul(num.div(den));
            }
            assert_relative_eq!(
                h.abs(),
                std::f64::consts::FRAC_1_SQRT_2,
                max_relative = 1e-10
            );
        }
    }

    proptest! {
        #[test]
        fn filtfilt_is_linear(
            order in 1..=MAX_ORDER,
            cutoff_fraction in 0.01f64..0.45,
            (x, y) in (40usize..300).prop_flat_map(|n| (
                prop::collection::vec(-1e3f64..1e3, n),
                prop::collection::vec(-1e3f64..1e3, n),
            )),
            alpha in -10.0f64..10.0,
            beta in -10.0f64..10.0,
        ) {
            let f = LowPass::butterworth(order, cutoff_fraction * 1000.0, 1000.0).unwrap();
            prop_assume!(x.len() > f.padlen());
            let combined: Vec<f64> = x.iter().zip(&y).map(|(a, b)| alpha * a + beta * b).collect();
            let lhs = f.filtfilt(&combined).unwrap();
            let fx = f.filtfilt(&x).unwrap();
            let fy = f.filtfilt(&y).unwrap();
            let scale = 1.0 + (alpha.abs() + beta.abs()) * 1e3;
            for i in 0..lhs.len() {
                let rhs = alpha * fx[i] + beta * fy[i];
                prop_assert!((lhs[i] - rhs).abs() <= 1e-10 * scale,
                    "i {}: {} vs {}", i, lhs[i], rhs);
            }
        }
    }
}
