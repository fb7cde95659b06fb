//! Power spectra of uniformly sampled signals (Welch's method: Hann-windowed, half-overlapping
//! segments, averaged periodograms), used to recognise channels that carry no physiological
//! signal: mains hum (a peak at 50/60 Hz) or white noise (a flat spectrum).

use super::{FilterError, check_rate, reject_non_finite};
use crate::units::Hz;

/// One-sided power spectrum: bin `k` is at `k × resolution`, from DC to the Nyquist frequency.
/// Powers are in the signal's unit squared per bin (the scale cancels in the ratios below).
#[derive(Debug, Clone, PartialEq)]
pub struct PowerSpectrum {
    pub resolution: Hz,
    pub power: Vec<f64>,
}

impl PowerSpectrum {
    /// Bins whose centre lies in `[lo, hi]`.
    fn bins(&self, lo: Hz, hi: Hz) -> impl Iterator<Item = f64> + '_ {
        let df = self.resolution.0;
        self.power.iter().enumerate().filter_map(move |(k, &p)| {
            let f = k as f64 * df;
            (f >= lo.0 && f <= hi.0).then_some(p)
        })
    }

    /// Total power in `[lo, hi]`.
    pub fn band_power(&self, lo: Hz, hi: Hz) -> f64 {
        self.bins(lo, hi).sum()
    }

    /// Fraction of the power above DC (bin 0 excluded) that lies in `[lo, hi]`; 0 for a
    /// signal without power.
    pub fn fraction_in(&self, lo: Hz, hi: Hz) -> f64 {
        let total: f64 = self.power.iter().skip(1).sum();
        if total > 0.0 { self.band_power(Hz(lo.0.max(self.resolution.0 * 0.5)), hi) / total } else { 0.0 }
    }

    /// Frequency below which half the power above DC lies (0 for a signal without power).
    pub fn median_frequency(&self) -> Hz {
        let total: f64 = self.power.iter().skip(1).sum();
        let mut cum = 0.0;
        for (k, p) in self.power.iter().enumerate().skip(1) {
            cum += p;
            if total > 0.0 && cum >= 0.5 * total {
                return Hz(k as f64 * self.resolution.0);
            }
        }
        Hz(0.0)
    }

    /// Spectral flatness (Wiener entropy) over `[lo, hi]`: geometric over arithmetic mean of the
    /// bin powers, 1 for white noise, near 0 for a peaked spectrum; 0 when the band is empty or
    /// has no power.
    pub fn flatness(&self, lo: Hz, hi: Hz) -> f64 {
        let (mut n, mut log_sum, mut sum) = (0usize, 0.0, 0.0);
        for p in self.bins(lo, hi) {
            if p <= 0.0 {
                return 0.0;
            }
            n += 1;
            log_sum += p.ln();
            sum += p;
        }
        if n == 0 || sum <= 0.0 {
            return 0.0;
        }
        let nf = n as f64;
        (log_sum / nf).exp() / (sum / nf)
    }
}

/// In-place iterative radix-2 FFT of `re + i·im`; the length must be a power of two.
fn fft(re: &mut [f64], im: &mut [f64]) {
    let n = re.len();
    let mut j = 0usize;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let angle = -2.0 * std::f64::consts::PI / len as f64;
        for start in (0..n).step_by(len) {
            for k in 0..len / 2 {
                let (s, c) = (angle * k as f64).sin_cos();
                let (a, b) = (start + k, start + k + len / 2);
                let tr = re[b] * c - im[b] * s;
                let ti = re[b] * s + im[b] * c;
                re[b] = re[a] - tr;
                im[b] = im[a] - ti;
                re[a] += tr;
                im[a] += ti;
            }
        }
        len <<= 1;
    }
}

/// Welch power spectrum of `x` (no NaN) with segments of `segment_len` samples (rounded up to a
/// power of two, at least 8; shortened to the largest power of two that fits a short signal),
/// Hann window, 50 % overlap, each segment's mean removed.
///
/// Errors: invalid rate, a non-finite sample, fewer than 8 samples.
pub fn welch_power(x: &[f64], rate: Hz, segment_len: usize) -> Result<PowerSpectrum, FilterError> {
    let fs = check_rate(rate)?;
    reject_non_finite(x)?;
    const MIN: usize = 8;
    if x.len() < MIN {
        return Err(FilterError::TooShort { len: x.len(), min: MIN });
    }
    let mut n = segment_len.max(MIN).checked_next_power_of_two().unwrap_or(MIN);
    while n > x.len() {
        n /= 2;
    }
    let window: Vec<f64> =
        (0..n).map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos()).collect();
    let mut power = vec![0.0; n / 2 + 1];
    let (mut re, mut im) = (vec![0.0; n], vec![0.0; n]);
    let mut segments = 0usize;
    let mut start = 0usize;
    while start + n <= x.len() {
        let seg = &x[start..start + n];
        let mean = seg.iter().sum::<f64>() / n as f64;
        for i in 0..n {
            re[i] = (seg[i] - mean) * window[i];
            im[i] = 0.0;
        }
        fft(&mut re, &mut im);
        for (k, p) in power.iter_mut().enumerate() {
            let two_sided = if k == 0 || k == n / 2 { 1.0 } else { 2.0 };
            *p += two_sided * (re[k] * re[k] + im[k] * im[k]);
        }
        segments += 1;
        start += n / 2;
    }
    let scale = 1.0 / (segments.max(1) as f64 * n as f64 * n as f64);
    for p in &mut power {
        *p *= scale;
    }
    Ok(PowerSpectrum { resolution: Hz(fs / n as f64), power })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(n: usize, seed: u64) -> Vec<f64> {
        // xorshift: deterministic uniform noise in [-1, 1).
        let mut s = seed.max(1);
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
            })
            .collect()
    }

    #[test]
    fn a_tone_lands_in_its_bin() {
        let fs = 1000.0;
        let x: Vec<f64> = (0..4000).map(|i| (2.0 * std::f64::consts::PI * 50.0 * i as f64 / fs).sin()).collect();
        let s = welch_power(&x, Hz(fs), 256).unwrap();
        assert!((s.resolution.0 - fs / 256.0).abs() < 1e-12);
        assert!(s.fraction_in(Hz(45.0), Hz(55.0)) > 0.99, "{}", s.fraction_in(Hz(45.0), Hz(55.0)));
        assert!(s.flatness(Hz(20.0), Hz(450.0)) < 0.05);
        assert!((s.median_frequency().0 - 50.0).abs() <= s.resolution.0);
        // Parseval (Hann window: mean power 0.5 × 3/8 × 8/3): the sum is the signal's variance.
        let total: f64 = s.power.iter().sum();
        assert!((total * 8.0 / 3.0 - 0.5).abs() < 0.02, "{total}");
    }

    #[test]
    fn white_noise_is_flat() {
        let x = noise(20000, 7);
        let s = welch_power(&x, Hz(2000.0), 256).unwrap();
        let f = s.flatness(Hz(20.0), Hz(900.0));
        assert!(f > 0.9, "{f}");
        let mains = s.fraction_in(Hz(45.0), Hz(65.0));
        assert!(mains < 0.05, "{mains}");
        // Half the power of white noise is below half the Nyquist frequency.
        assert!((s.median_frequency().0 - 500.0).abs() < 30.0, "{:?}", s.median_frequency());
    }

    #[test]
    fn bad_input() {
        assert!(welch_power(&[1.0; 4], Hz(100.0), 256).is_err());
        assert!(welch_power(&[1.0, f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], Hz(100.0), 8).is_err());
        assert!(welch_power(&[0.0; 16], Hz(0.0), 8).is_err());
        let s = welch_power(&[0.0; 16], Hz(100.0), 8).unwrap();
        assert_eq!((s.fraction_in(Hz(1.0), Hz(50.0)), s.flatness(Hz(1.0), Hz(50.0))), (0.0, 0.0));
    }
}
