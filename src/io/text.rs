//! Fast number formatting for the text formats: the shortest digits that
//! read back as the same number, written as plain decimals like Rust's
//! `Display` (`0.0000001`, `100000000000000000000`, `1`, `-0`).
//!
//! `ryu` finds the shortest digits several times faster than the standard
//! formatter; it writes some values with an exponent (`1e-7`) and integers
//! with `.0`, so its output is rewritten into the plain form. Where two
//! shortest digit strings are equally close (`-3643277.25` as f32 reads
//! back from both `.2` and `.3`), ryu rounds the last digit to even and
//! `Display` up; otherwise the two agree (tested on random bit patterns).

/// Appends `x` in its shortest round-trip form, as plain decimal.
#[inline]
pub fn push_f32(out: &mut Vec<u8>, x: f32) {
    if !x.is_finite() {
        out.extend_from_slice(x.to_string().as_bytes());
        return;
    }
    // ryu writes an exponent only outside 10^-6 ≤ |x| < 10^13 (its
    // `pretty::format32`): inside, where samples are, no scan for one
    // (the range checked keeps a decade of margin at each end).
    let exponent = !(1e-5..1e12).contains(&x.abs());
    // SAFETY: ryu writes at most 16 bytes for an f32, and `push_digits` gives it 16.
    push_digits::<16>(out, exponent, |at| unsafe { ryu::raw::format32(x, at) });
}

/// Appends `x` in its shortest round-trip form, as plain decimal.
#[inline]
pub fn push_f64(out: &mut Vec<u8>, x: f64) {
    if !x.is_finite() {
        out.extend_from_slice(x.to_string().as_bytes());
        return;
    }
    // SAFETY: ryu writes at most 24 bytes for an f64, and `push_digits` gives it 24.
    push_digits::<24>(out, true, |at| unsafe { ryu::raw::format64(x, at) });
}

/// Lets `write` put ryu's digits (at most `MAX` bytes) straight at the end
/// of `out`, then makes them plain (looking for an exponent if they may
/// have one). Writing in place saves a copy per number, which the text
/// formats spend a tenth of their time on otherwise.
#[inline]
fn push_digits<const MAX: usize>(out: &mut Vec<u8>, may_have_exponent: bool, write: impl FnOnce(*mut u8) -> usize) {
    out.reserve(MAX);
    let start = out.len();
    // SAFETY: `reserve` left at least MAX writable bytes after `start`, and
    // `write` initialises the `n ≤ MAX` bytes that `set_len` then covers.
    unsafe {
        let n = write(out.as_mut_ptr().add(start));
        debug_assert!(n <= MAX);
        out.set_len(start + n);
    }
    let digits = &out[start..];
    if may_have_exponent && digits.contains(&b'e') {
        let mut copy = [0u8; MAX];
        copy[..digits.len()].copy_from_slice(digits);
        let n = digits.len();
        out.truncate(start);
        push_plain(out, &copy[..n]);
    } else if digits.ends_with(b".0") {
        out.truncate(out.len() - 2);
    }
}

/// A text of at most `N` bytes in a fixed array, appended with one copy of
/// all `N`: a copy of the text's own length is a call to memmove, and the
/// CSV rows' two short copies spent a tenth of their time in it.
#[derive(Debug, Clone, Copy)]
pub struct Short<const N: usize> {
    bytes: [u8; N],
    len: usize,
}

impl<const N: usize> Short<N> {
    /// `text`, if it has at most `N` bytes.
    #[must_use]
    pub fn new(text: &[u8]) -> Option<Self> {
        let mut bytes = [0; N];
        bytes.get_mut(..text.len())?.copy_from_slice(text);
        Some(Short { bytes, len: text.len() })
    }

    /// Appends the text to `out`.
    #[inline]
    pub fn push_to(&self, out: &mut Vec<u8>) {
        out.reserve(N);
        // SAFETY: `reserve` left N writable bytes after the end, which the
        // copy fills; `set_len` covers the first len ≤ N of them.
        unsafe {
            std::ptr::copy_nonoverlapping(self.bytes.as_ptr(), out.as_mut_ptr().add(out.len()), N);
            out.set_len(out.len() + self.len);
        }
    }
}

/// Appends an unsigned integer in decimal.
#[inline]
pub fn push_uint(out: &mut Vec<u8>, x: u64) {
    let mut buf = itoa::Buffer::new();
    out.extend_from_slice(buf.format(x).as_bytes());
}

/// Rewrites ryu's `[-]d[.ddd][e[-]x]` into plain decimal without a
/// trailing `.0`.
#[inline]
fn push_plain(out: &mut Vec<u8>, s: &[u8]) {
    let Some(e) = s.iter().position(|&b| b == b'e') else {
        let s = s.strip_suffix(b".0").unwrap_or(s);
        out.extend_from_slice(s);
        return;
    };
    let (mantissa, exp) = (&s[..e], &s[e + 1..]);
    let exp: i32 = std::str::from_utf8(exp).ok().and_then(|x| x.parse().ok()).unwrap_or(0);
    let (neg, mantissa) = match mantissa.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, mantissa),
    };
    if neg {
        out.push(b'-');
    }
    // The digits without the point; the point goes after `point` of them.
    let mut digits = [0u8; 24];
    let mut n = 0;
    for &b in mantissa.iter().filter(|b| b.is_ascii_digit()) {
        digits[n] = b;
        n += 1;
    }
    let digits = &digits[..n];
    let point = 1 + exp;
    if point <= 0 {
        out.extend_from_slice(b"0.");
        out.extend(std::iter::repeat_n(b'0', (-point) as usize));
        out.extend_from_slice(digits);
    } else if point as usize >= digits.len() {
        out.extend_from_slice(digits);
        out.extend(std::iter::repeat_n(b'0', point as usize - digits.len()));
    } else {
        out.extend_from_slice(&digits[..point as usize]);
        out.push(b'.');
        out.extend_from_slice(&digits[point as usize..]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::workload::Rng;

    fn f32_text(x: f32) -> String {
        let mut v = Vec::new();
        push_f32(&mut v, x);
        String::from_utf8(v).unwrap()
    }

    fn f64_text(x: f64) -> String {
        let mut v = Vec::new();
        push_f64(&mut v, x);
        String::from_utf8(v).unwrap()
    }

    #[test]
    fn text_f32_matches_display_on_special_values() {
        let specials = [0.0, -0.0, 1.0, -1.0, 0.1, 1e-7, 1.5e-45, f32::MIN_POSITIVE, f32::MAX, f32::MIN, 1e20, 123456790.0, 0.5, 3.0e-5, 16777216.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
        for x in specials {
            assert_eq!(f32_text(x), format!("{x}"), "{x:e}");
        }
    }

    /// The text reads back as the same bits, is as short as `Display`'s,
    /// has no exponent, and equals `Display` except on the ties above.
    fn check_f32(x: f32, ties: &mut usize) {
        let got = f32_text(x);
        let want = format!("{x}");
        if !x.is_finite() {
            assert_eq!(got, want);
            return;
        }
        assert_eq!(got.parse::<f32>().unwrap().to_bits(), x.to_bits(), "{got}");
        assert_eq!(got.len(), want.len(), "{got} vs {want}");
        assert!(!got.contains('e'));
        if got != want {
            // Same digits but the last, one apart.
            assert_eq!(got[..got.len() - 1], want[..want.len() - 1], "{got} vs {want}");
            *ties += 1;
        }
    }

    #[test]
    fn text_f32_round_trips_as_short_as_display_on_random_bits() {
        let mut r = Rng::new(11);
        let mut ties = 0;
        for _ in 0..400_000 {
            check_f32(f32::from_bits((r.unit() * 4294967296.0) as u32), &mut ties);
        }
        // Ties are rare: 0.2 % of random bit patterns.
        assert!(ties < 4000, "{ties} ties");
        // Values of the size samples have.
        let mut ties = 0;
        for _ in 0..200_000 {
            check_f32(((r.unit() - 0.5) * 200.0) as f32, &mut ties);
        }
        assert!(ties < 2000, "{ties} ties");
    }

    /// Around the magnitudes where ryu switches to an exponent and where
    /// `push_f32` stops looking for one, and every power of ten.
    #[test]
    fn text_f32_is_plain_around_the_exponent_thresholds() {
        let mut ties = 0;
        for p in -45..=38 {
            let at = format!("1e{p}").parse::<f32>().unwrap().to_bits();
            for bits in at.saturating_sub(3000)..=at.saturating_add(3000).min(f32::MAX.to_bits()) {
                check_f32(f32::from_bits(bits), &mut ties);
                check_f32(-f32::from_bits(bits), &mut ties);
            }
        }
        assert!(ties < 1000, "{ties} ties");
    }

    #[test]
    fn short_texts_append_their_own_bytes_only() {
        let mut out = b"ab".to_vec();
        Short::<8>::new(b"cdefgh").unwrap().push_to(&mut out);
        Short::<8>::new(b"").unwrap().push_to(&mut out);
        Short::<8>::new(b"12345678").unwrap().push_to(&mut out);
        assert_eq!(out, b"abcdefgh12345678");
        assert!(Short::<8>::new(b"123456789").is_none());
    }

    #[test]
    fn text_f64_round_trips_as_short_as_display() {
        let mut r = Rng::new(12);
        for _ in 0..200_000 {
            let x = f64::from_bits(((r.unit() * 4294967296.0) as u64) << 32 | (r.unit() * 4294967296.0) as u64);
            let got = f64_text(x);
            if x.is_finite() {
                assert_eq!(got.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{got}");
            }
            assert_eq!(got.len(), format!("{x}").len(), "{got}");
        }
        // The parameters t = j / n print exactly as before.
        for n in 1..200u32 {
            for j in 0..=n {
                let t = f64::from(j) / f64::from(n);
                assert_eq!(f64_text(t), format!("{t}"));
            }
        }
    }
}
