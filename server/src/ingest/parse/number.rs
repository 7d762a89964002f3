//! Numbers as sketches and exporters print them.
//!
//! An Arduino `Print::print(float)` writes an optional `-`, digits, `.` and a
//! fixed number of decimals (2 by default), or the words `nan`, `inf`, `ovf`
//! (`ArduinoCore-avr` `Print.cpp`); `print(int)` writes plain decimal. Desktop
//! exporters add: exponents (C `%e`/`%g`, Python `repr` and so pandas
//! `to_csv()`, numpy `savetxt`, MATLAB `writematrix`, LabVIEW, Excel
//! `1,5E-03`), a leading `+`, `.5` and `5.`, surrounding spaces and double
//! quotes (`"1.5"`), and a decimal comma (spreadsheets in most of Europe).
//!
//! The value is exactly what `str::parse::<f64>` gives for the same text once
//! the quotes and spaces are removed and a decimal comma is made a point: the
//! grammar is std's (`[+-]digits[.digits][(e|E)[+-]digits]`, at least one
//! mantissa digit), checked here, and the conversion is correctly rounded as
//! std's is: from the digits read, by Clinger's exact path or Eisel–Lemire
//! ([`magnitude_of`]), else fast-float2's from the text. `nan`, `inf`, `infinity`, `ovf`, C's
//! `nan(…)`, MSVC's `1.#INF`/`1.#IND`/`1.#QNAN` and values that overflow f64
//! are [`NumberError::NonFinite`].
//!
//! Beside the value, a number carries its *decimal grid*: `d` such that the
//! value is an integer of at most [`MAX_GRID_DIGITS`] digits times `10^-d`,
//! `d ≤` [`MAX_GRID_DECIMALS`], as close to the printed decimals as possible
//! (`-8.71113e-05` → 10, `10.16` → 2, `1E+03` → 0). Storage uses it to encode
//! values losslessly as integers; a number without a grid (`1.2246468e-16`,
//! `0.30000000000000004`) is stored as its exact f64.

use super::DecimalSeparator;
use super::powers_of_five::{LARGEST_POWER_OF_FIVE, POWERS_OF_FIVE, SMALLEST_POWER_OF_FIVE};

/// Most decimals of a grid: 1e-12 m/s² keeps ±17 g (167 m/s²) below 2^48 grid steps.
pub(crate) const MAX_GRID_DECIMALS: u8 = 12;
/// Most significant digits of a grid value: below 2^53, so the integer is exact in an f64.
pub(crate) const MAX_GRID_DIGITS: i64 = 15;

/// A number as printed: its value, and the decimal grid it lies on, if any.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Printed {
    value: f64,
    grid: Option<u8>,
    integer: bool,
    mark: Option<DecimalSeparator>,
}

/// Why a field is not a number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum NumberError {
    /// `nan`, `inf`, `ovf` and the like, or a value beyond the f64 range.
    NonFinite,
    /// Anything else that is not a decimal number.
    Invalid,
}

impl Printed {
    /// The value, as `str::parse::<f64>` gives it.
    pub fn value(self) -> f64 {
        self.value
    }

    /// True when printed as a plain integer: digits only, no decimal mark or exponent.
    pub fn is_integer(self) -> bool {
        self.integer
    }

    /// Decimals of the grid the value lies on (see the module docs), `None` when off-grid.
    pub fn grid_decimals(self) -> Option<u8> {
        self.grid
    }

    /// The decimal mark printed, if any.
    pub fn decimal_mark(self) -> Option<DecimalSeparator> {
        self.mark
    }
}

/// Parses one field with a decimal point (the sketch formats).
pub(crate) fn parse_printed(field: &str) -> Result<Printed, NumberError> {
    parse_number(field.as_bytes(), Some(DecimalSeparator::Point))
}

/// Parses one field; `decimal` is the mark allowed, `None` for either (the
/// caller learns which from [`Printed::decimal_mark`]).
pub(crate) fn parse_number(
    field: &[u8],
    decimal: Option<DecimalSeparator>,
) -> Result<Printed, NumberError> {
    let text = unquote(field.trim_ascii());
    match parse_prefix(text, decimal) {
        Ok((printed, len)) if len == text.len() => Ok(printed),
        Err(NumberError::NonFinite) => Err(NumberError::NonFinite),
        _ => {
            let body = match text.first() {
                Some(b'-' | b'+') => &text[1..],
                _ => text,
            };
            Err(match is_non_finite_word(body) {
                true => NumberError::NonFinite,
                false => NumberError::Invalid,
            })
        }
    }
}

/// Parses the number at the start of `text` (std's grammar, see the module docs) and
/// returns it with the bytes it spans; what follows is the caller's to check.
/// [`NumberError::NonFinite`] for a value beyond the f64 range.
fn parse_prefix(
    text: &[u8],
    decimal: Option<DecimalSeparator>,
) -> Result<(Printed, usize), NumberError> {
    let sign_len = usize::from(matches!(text.first(), Some(b'-' | b'+')));
    let (scan, body_len) = scan(&text[sign_len..], decimal).ok_or(NumberError::Invalid)?;
    let number = &text[..sign_len + body_len];
    let value = match scan.magnitude() {
        Some(magnitude) if sign_len == 1 && text[0] == b'-' => -magnitude,
        Some(magnitude) => magnitude,
        None => {
            let comma_at =
                (scan.mark == Some(DecimalSeparator::Comma)).then_some(sign_len + scan.mark_at);
            convert_text(number, comma_at).ok_or(NumberError::Invalid)?
        }
    };
    if !value.is_finite() {
        return Err(NumberError::NonFinite);
    }
    let printed = Printed {
        value,
        grid: scan.grid(),
        integer: scan.mark.is_none() && !scan.exponent_printed,
        mark: scan.mark,
    };
    Ok((printed, number.len()))
}

/// A bare number as the row reader takes it: its value and decimal grid, as
/// [`parse_number`] gives them for the same text.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Plain {
    pub value: f64,
    pub grid: Option<u8>,
}

/// A field that is a bare number (`-8.71113e-05`, `9,81` with a decimal comma) at the
/// start of `text`, read in one pass over its bytes, with the bytes it spans: no
/// quotes, no leading spaces, no words, at most 19 significant digits and a
/// five-digit exponent (what every exporter prints). `None` for anything else; the
/// caller then takes the general path ([`parse_number`]), which reads every number
/// std reads and names the reason for the rest. Where both answer they agree: the
/// value is [`magnitude_of`]'s (the general path's too), and the grid is
/// [`Scan::grid`]'s rule.
pub(crate) fn parse_plain(text: &[u8], decimal: DecimalSeparator) -> Option<(Plain, usize)> {
    let mark = match decimal {
        DecimalSeparator::Point => b'.',
        DecimalSeparator::Comma => b',',
    };
    let signed = matches!(text.first(), Some(b'-' | b'+'));
    let start = usize::from(signed);
    let mut mantissa = 0u64;
    let integer_end = digit_run(text, start, &mut mantissa);
    let mut end = integer_end;
    let mut fraction_len = 0;
    let marked = text.get(integer_end) == Some(&mark);
    if marked {
        end = digit_run(text, integer_end + 1, &mut mantissa);
        fraction_len = end - integer_end - 1;
    }
    let integer_len = integer_end - start;
    let total = integer_len + fraction_len;
    if total == 0 {
        return None;
    }
    let mut exponent: i64 = 0;
    if let Some(b'e' | b'E') = text.get(end) {
        let exponent_signed = matches!(text.get(end + 1), Some(b'-' | b'+'));
        let digits_start = end + 1 + usize::from(exponent_signed);
        let mut i = digits_start;
        while let Some(&d) = text.get(i)
            && d.is_ascii_digit()
        {
            if i - digits_start == 5 {
                return None;
            }
            exponent = exponent * 10 + i64::from(d - b'0');
            i += 1;
        }
        if i == digits_start {
            return None;
        }
        if text[end + 1] == b'-' {
            exponent = -exponent;
        }
        end = i;
    }
    // Digits from the first non-zero one of integer ++ fraction: those of the
    // mantissa while it cannot have wrapped, else counted past the leading zeros.
    let mantissa_digits = match (total <= 19, mantissa) {
        (true, 0) => 0,
        (true, m) => m.ilog10() as usize + 1,
        (false, _) => {
            let digit = |k: usize| match k < integer_len {
                true => text[start + k],
                false => text[start + k + 1],
            };
            let mut leading = 0;
            while leading < total && digit(leading) == b'0' {
                leading += 1;
            }
            total - leading
        }
    };
    if mantissa_digits > 19 {
        return None;
    }
    // The mantissa holds exactly the digits from the first non-zero one: its
    // trailing decimal zeros are the printed ones.
    let mut trailing_zeros = 0;
    if mantissa != 0 {
        let mut m = mantissa;
        while m.is_multiple_of(10) {
            m /= 10;
            trailing_zeros += 1;
        }
    }
    let decimals = fraction_len as i64 - exponent;
    let significant = match mantissa {
        0 => 0,
        _ => mantissa_digits as i64 - trailing_zeros,
    };
    let grid = grid_of(significant, trailing_zeros, decimals);
    let number = &text[..end];
    let value = match magnitude_of(mantissa, -decimals) {
        Some(magnitude) if text[0] == b'-' => -magnitude,
        Some(magnitude) => magnitude,
        None => {
            let comma_at = (decimal == DecimalSeparator::Comma && marked).then_some(integer_end);
            convert_text(number, comma_at)?
        }
    };
    value.is_finite().then_some((Plain { value, grid }, end))
}

/// `mantissa × 10^exponent10` for a mantissa read exactly (at most 19 digits): 0, or
/// Clinger's one correctly rounded operation (an integer up to 2^53 times or over an
/// exact power of ten), or [`eisel_lemire`]; `None` when neither settles it and the
/// text must be converted ([`convert_text`]).
fn magnitude_of(mantissa: u64, exponent10: i64) -> Option<f64> {
    if mantissa == 0 {
        return Some(0.0);
    }
    if mantissa <= 1 << 53
        && let Some(&power) = EXACT_POWERS_OF_TEN.get(exponent10.unsigned_abs() as usize)
    {
        let m = mantissa as f64;
        return Some(if exponent10 < 0 { m / power } else { m * power });
    }
    eisel_lemire(mantissa, exponent10)
}

/// Converts a number's text (fast-float2), its decimal comma at `comma_at` read as a
/// point.
fn convert_text(number: &[u8], comma_at: Option<usize>) -> Option<f64> {
    match comma_at {
        Some(at) => convert_with_point(number, at),
        None => fast_float2::parse::<f64, _>(number).ok(),
    }
}

/// `w × 10^q` correctly rounded to the nearest f64 (ties to even), for a non-zero `w`
/// of at most 19 digits, by the Eisel–Lemire algorithm (Lemire, "Number Parsing at a
/// Gigabyte per Second", Software: Practice and Experience 51(8), 2021, §5–§9): `w`
/// normalised times the 128-bit significand of 5^q ([`POWERS_OF_FIVE`]), the exponent
/// from log2(10). `None` in the rare cases where the truncated product cannot settle
/// the rounding; the caller then converts the text (fast-float2, which starts the same
/// way and goes on with big integers). Infinite past the f64 range, 0 below it.
fn eisel_lemire(w: u64, q: i64) -> Option<f64> {
    const MANTISSA_BITS: i32 = 52;
    const MINIMUM_EXPONENT: i32 = -1023;
    const INFINITE_POWER: i32 = 0x7FF;
    if w == 0 || q < SMALLEST_POWER_OF_FIVE {
        return Some(0.0);
    }
    if q > LARGEST_POWER_OF_FIVE {
        return Some(f64::INFINITY);
    }
    let leading_zeros = w.leading_zeros();
    let w = w << leading_zeros;
    // The product's high 128 bits; the low word only when the high one may carry.
    let (high5, low5) = POWERS_OF_FIVE[(q - SMALLEST_POWER_OF_FIVE) as usize];
    let product = u128::from(w) * u128::from(high5);
    let (mut low, mut high) = (product as u64, (product >> 64) as u64);
    let precision_mask = u64::MAX >> (MANTISSA_BITS + 3);
    if high & precision_mask == precision_mask {
        let second_high = ((u128::from(w) * u128::from(low5)) >> 64) as u64;
        low = low.wrapping_add(second_high);
        if second_high > low {
            high += 1;
        }
    }
    // The truncated product may be one short of a half-way point: only exact (q in
    // -27..=55, where 5^|q| fits the 128 bits) products can be trusted there.
    if low == u64::MAX && !(-27..=55).contains(&q) {
        return None;
    }
    let upper_bit = (high >> 63) as i32;
    let shift = upper_bit + 64 - MANTISSA_BITS - 3;
    let mut mantissa = high >> shift;
    // floor(q · log2(10)) + 63, exact for |q| ≤ 1400 (152170 + 65536 = 2^16 · log2 10).
    let power = (((q as i32).wrapping_mul(152_170 + 65_536)) >> 16) + 63;
    let mut power2 = power + upper_bit - leading_zeros as i32 - MINIMUM_EXPONENT;
    if power2 <= 0 {
        if -power2 + 1 >= 64 {
            return Some(0.0);
        }
        // Subnormal: shift into place and round.
        mantissa >>= -power2 + 1;
        mantissa += mantissa & 1;
        mantissa >>= 1;
        let biased = u64::from(mantissa >= 1 << MANTISSA_BITS);
        return Some(f64::from_bits(mantissa | (biased << MANTISSA_BITS)));
    }
    // Exactly half-way between two floats (only possible for small |q|): to even.
    if low <= 1 && (-4..=23).contains(&q) && mantissa & 3 == 1 && mantissa << shift == high {
        mantissa &= !1;
    }
    mantissa += mantissa & 1;
    mantissa >>= 1;
    if mantissa >= 2 << MANTISSA_BITS {
        mantissa = 1 << MANTISSA_BITS;
        power2 += 1;
    }
    mantissa &= !(1 << MANTISSA_BITS);
    if power2 >= INFINITE_POWER {
        return Some(f64::INFINITY);
    }
    Some(f64::from_bits(
        mantissa | ((power2 as u64) << MANTISSA_BITS),
    ))
}

/// A byte a printed number may hold (digits, sign, marks, exponent).
pub(crate) fn is_number_byte(byte: u8) -> bool {
    matches!(byte, b'0'..=b'9' | b'-' | b'+' | b'.' | b',' | b'e' | b'E')
}

/// The field inside one pair of double quotes, trimmed again (`" 1.5 "`).
fn unquote(text: &[u8]) -> &[u8] {
    match text {
        [b'"', inner @ .., b'"'] => inner.trim_ascii(),
        _ => text,
    }
}

fn is_non_finite_word(body: &[u8]) -> bool {
    const WORDS: [&[u8]; 4] = [b"nan", b"inf", b"infinity", b"ovf"];
    WORDS.iter().any(|word| body.eq_ignore_ascii_case(word))
        // C99 `nan(n-char-sequence)`, MSVC `-nan(ind)`.
        || body.len() > 4 && body[..4].eq_ignore_ascii_case(b"nan(") && body.ends_with(b")")
        // MSVC before 2015: `1.#INF`, `-1.#IND`, `1.#QNAN`, `1.#SNAN` (with digits after).
        || body.starts_with(b"1.#")
}

/// What the syntax check learnt about a number.
struct Scan {
    /// Significant digits, without leading and trailing zeros (0 for a zero value).
    significant: i64,
    /// Zeros after the last non-zero digit.
    trailing_zeros: i64,
    /// Printed decimals: fraction digits minus the exponent (may be negative).
    decimals: i64,
    mark: Option<DecimalSeparator>,
    /// Index of the decimal mark in the body.
    mark_at: usize,
    exponent_printed: bool,
    /// The digits read as one integer, from the first non-zero digit (valid while
    /// `mantissa_digits` ≤ 19).
    mantissa: u64,
    /// Digits from the first non-zero one on.
    mantissa_digits: u32,
    /// The value is `mantissa × 10^exponent10`.
    exponent10: i64,
}

/// The powers of ten an f64 holds exactly: 10^k = 2^k · 5^k, and 5^22 < 2^53.
const EXACT_POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

impl Scan {
    /// The magnitude from the digits read ([`magnitude_of`]) while they fit a u64;
    /// `None` for the rest, whose text is converted.
    fn magnitude(&self) -> Option<f64> {
        match self.mantissa_digits {
            0 => Some(0.0),
            1..=19 => magnitude_of(self.mantissa, self.exponent10),
            _ => None,
        }
    }

    /// The grid closest to the printed decimals on which the value is an
    /// integer of at most [`MAX_GRID_DIGITS`] digits, at most [`MAX_GRID_DECIMALS`].
    fn grid(&self) -> Option<u8> {
        grid_of(self.significant, self.trailing_zeros, self.decimals)
    }
}

/// The grid closest to `decimals` printed decimals on which a value of `significant`
/// significant digits followed by `trailing_zeros` zeros is an integer of at most
/// [`MAX_GRID_DIGITS`] digits, at most [`MAX_GRID_DECIMALS`]; `None` when there is none.
fn grid_of(significant: i64, trailing_zeros: i64, decimals: i64) -> Option<u8> {
    let max = i64::from(MAX_GRID_DECIMALS);
    if significant == 0 {
        return u8::try_from(decimals.clamp(0, max)).ok();
    }
    // value = m × 10^(z − d) with m of s digits; on grid g it is m × 10^(z − d + g).
    let finest = (decimals - trailing_zeros).max(0);
    let coarsest_fit = MAX_GRID_DIGITS - significant - trailing_zeros + decimals;
    let grid = decimals.clamp(0, max).min(coarsest_fit);
    if grid >= finest {
        u8::try_from(grid).ok()
    } else {
        None
    }
}

/// Reads std's float grammar from the start of the unsigned body; with the bytes it
/// spans, or `None` if no number starts there (no mantissa digit, or an exponent
/// mark without digits).
fn scan(body: &[u8], decimal: Option<DecimalSeparator>) -> Option<(Scan, usize)> {
    let mut mantissa = 0u64;
    let integer_end = digit_run(body, 0, &mut mantissa);
    let mut scan = Scan {
        significant: 0,
        trailing_zeros: 0,
        decimals: 0,
        mark: None,
        mark_at: 0,
        exponent_printed: false,
        mantissa: 0,
        mantissa_digits: 0,
        exponent10: 0,
    };
    let mut end = integer_end;
    let mut fraction = 0..0;
    if let Some(&b) = body.get(integer_end)
        && (b == b'.' || b == b',')
    {
        let mark = if b == b'.' {
            DecimalSeparator::Point
        } else {
            DecimalSeparator::Comma
        };
        if decimal.is_none_or(|allowed| allowed == mark) {
            scan.mark = Some(mark);
            scan.mark_at = integer_end;
            end = digit_run(body, integer_end + 1, &mut mantissa);
            fraction = integer_end + 1..end;
        }
    }
    let (integer, fraction) = (&body[..integer_end], &body[fraction]);
    let total = integer.len() + fraction.len();
    if total == 0 {
        return None;
    }
    // Zeros before the first and after the last non-zero digit of integer ++ fraction.
    let zeros = |digits: &[u8]| digits.iter().take_while(|&&d| d == b'0').count();
    let zeros_back = |digits: &[u8]| digits.iter().rev().take_while(|&&d| d == b'0').count();
    let leading = match zeros(integer) {
        n if n == integer.len() => n + zeros(fraction),
        n => n,
    };
    if leading < total {
        let trailing = match zeros_back(fraction) {
            n if n == fraction.len() => n + zeros_back(integer),
            n => n,
        };
        scan.trailing_zeros = trailing as i64;
        scan.significant = (total - leading - trailing) as i64;
    }
    scan.mantissa_digits = (total - leading) as u32;
    scan.mantissa = mantissa;
    let mut exponent: i64 = 0;
    if let Some(b'e' | b'E') = body.get(end) {
        let signed = matches!(body.get(end + 1), Some(b'-' | b'+'));
        let digits_start = end + 1 + usize::from(signed);
        let digits_end = body[digits_start..]
            .iter()
            .position(|b| !b.is_ascii_digit())
            .map_or(body.len(), |n| digits_start + n);
        if digits_end == digits_start {
            return None;
        }
        scan.exponent_printed = true;
        // Saturating: anything past ±10^6 is 0 or overflow for an f64 anyway.
        for &d in &body[digits_start..digits_end] {
            exponent = (exponent * 10 + i64::from(d - b'0')).min(1_000_000);
        }
        if body[end + 1] == b'-' {
            exponent = -exponent;
        }
        end = digits_end;
    }
    scan.decimals = fraction.len() as i64 - exponent;
    scan.exponent10 = -scan.decimals;
    Some((scan, end))
}

/// Reads the run of decimal digits of `bytes` from `at` into `mantissa` (times ten per
/// digit, wrapping: exact while at most 19 digits follow the first non-zero one) and
/// returns where the run ends. Eight digits at a time where eight follow, as
/// fast-float2 and simdjson read them.
fn digit_run(bytes: &[u8], at: usize, mantissa: &mut u64) -> usize {
    let mut i = at;
    while let Some(eight) = bytes.get(i..i + 8) {
        let mut word = [0u8; 8];
        word.copy_from_slice(eight);
        let v = u64::from_le_bytes(word);
        // Every byte in 0x30..=0x39: neither adding 0x46 nor subtracting 0x30 sets its top bit.
        if (v.wrapping_add(0x4646_4646_4646_4646) | v.wrapping_sub(0x3030_3030_3030_3030))
            & 0x8080_8080_8080_8080
            != 0
        {
            break;
        }
        let v = v - 0x3030_3030_3030_3030;
        let v = v * 10 + (v >> 8);
        let high = (v & 0x0000_00FF_0000_00FF).wrapping_mul(100 + (1_000_000 << 32));
        let low = ((v >> 16) & 0x0000_00FF_0000_00FF).wrapping_mul(1 + (10_000 << 32));
        let v = u64::from((high.wrapping_add(low) >> 32) as u32);
        *mantissa = mantissa.wrapping_mul(100_000_000).wrapping_add(v);
        i += 8;
    }
    while let Some(&b) = bytes.get(i)
        && b.is_ascii_digit()
    {
        *mantissa = mantissa.wrapping_mul(10).wrapping_add(u64::from(b - b'0'));
        i += 1;
    }
    i
}

/// Converts `text` with the decimal comma at `comma_at` replaced by a point.
fn convert_with_point(text: &[u8], comma_at: usize) -> Option<f64> {
    const STACK: usize = 64;
    let mut stack = [0u8; STACK];
    let mut heap = Vec::new();
    let buffer: &mut [u8] = if text.len() <= STACK {
        &mut stack[..text.len()]
    } else {
        heap.resize(text.len(), 0);
        &mut heap
    };
    buffer.copy_from_slice(text);
    buffer[comma_at] = b'.';
    fast_float2::parse::<f64, _>(&*buffer).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn value(text: &str) -> f64 {
        parse_printed(text).unwrap().value()
    }

    fn grid(text: &str) -> Option<u8> {
        parse_printed(text).unwrap().grid_decimals()
    }

    #[test]
    fn parses_what_print_writes() {
        assert_eq!(value("10.16"), 10.16);
        assert_eq!(grid("10.16"), Some(2));
        assert_eq!(value("-0.00").to_bits(), (-0.0f64).to_bits());
        assert_eq!(grid("-0.00"), Some(2));
        assert_eq!(value("-107"), -107.0);
        assert!(parse_printed("-107").unwrap().is_integer());
        assert!(!parse_printed("1.0").unwrap().is_integer());
        assert!(!parse_printed("1e3").unwrap().is_integer());
        assert_eq!(value("+3"), 3.0);
        assert_eq!(value(".5"), 0.5);
        assert_eq!(value("5."), 5.0);
    }

    #[test]
    fn exporter_syntax_is_std_syntax() {
        for text in [
            "1e-5",
            "1E+03",
            "-8.7e-05",
            "-8.71113e-05",
            "1.2246468e-16",
            "+.5e1",
            "1.e5",
            "0.30000000000000004",
            "1e-400",
            "123456789012345678901234567890",
        ] {
            assert_eq!(
                value(text).to_bits(),
                text.parse::<f64>().unwrap().to_bits(),
                "{text}"
            );
        }
        assert_eq!(value("  \"1.5\"  "), 1.5);
        assert_eq!(value("\" -2.25 \""), -2.25);
    }

    /// The Eisel–Lemire conversion against `str::parse` for every power of ten of the
    /// table and mantissas of every length, half-way cases and the ends of u64
    /// included: where it answers, the same f64.
    #[test]
    fn eisel_lemire_agrees_with_std_at_every_power() {
        let mut mantissas = vec![1, 2, 3, 5, 7, 9, 10, 99, 12345, 9_007_199_254_740_993];
        mantissas.extend([(1u64 << 53) - 1, 1 << 53, (1 << 53) + 1, (1 << 54) + 2]);
        mantissas.extend([
            u64::MAX,
            10_000_000_000_000_000_000,
            18_446_744_073_709_551_000,
        ]);
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        for digits in 1..=19u32 {
            for _ in 0..4 {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                mantissas.push(x % 10u64.pow(digits).max(1) + u64::from(digits == 1));
            }
        }
        let mut answered = 0;
        for q in -360i64..=330 {
            for &w in &mantissas {
                let expected: f64 = format!("{w}e{q}").parse().unwrap();
                if let Some(got) = eisel_lemire(w, q) {
                    assert_eq!(got.to_bits(), expected.to_bits(), "{w}e{q}");
                    answered += 1;
                }
            }
        }
        let total = 691 * mantissas.len();
        assert!(
            answered * 100 > total * 99,
            "{answered} of {total} answered"
        );
    }

    #[test]
    fn grids_follow_the_printed_decimals() {
        assert_eq!(grid("-8.71113e-05"), Some(10));
        assert_eq!(grid("1.5E-03"), Some(4));
        assert_eq!(grid("1E+03"), Some(0));
        assert_eq!(grid("9.810000000000000"), Some(12));
        assert_eq!(grid("0.000000000000"), Some(12));
        assert_eq!(grid("1.2246468e-16"), None);
        assert_eq!(grid("0.30000000000000004"), None);
        assert_eq!(grid("1234567890123456"), None);
        assert_eq!(grid("123456789012345"), Some(0));
    }

    #[test]
    fn decimal_comma_only_where_allowed() {
        let comma = Some(DecimalSeparator::Comma);
        let parsed = parse_number(b"-0,12", comma).unwrap();
        assert_eq!(parsed.value(), -0.12);
        assert_eq!(parsed.grid_decimals(), Some(2));
        assert_eq!(parse_number(b"1,5E-03", comma).unwrap().value(), 1.5e-3);
        assert_eq!(parse_number(b"\"9,81\"", None).unwrap().value(), 9.81);
        assert_eq!(
            parse_number(b"9,81", None).unwrap().decimal_mark(),
            Some(DecimalSeparator::Comma)
        );
        assert_eq!(
            parse_number(b"1.5", comma),
            Err(NumberError::Invalid),
            "a point where a comma is the mark"
        );
        assert_eq!(parse_printed("1,5"), Err(NumberError::Invalid));
        assert_eq!(parse_number(b"1,5,0", None), Err(NumberError::Invalid));
        let long = format!("0,{}", "1".repeat(100));
        assert_eq!(
            parse_number(long.as_bytes(), comma).unwrap().value(),
            long.replace(',', ".").parse::<f64>().unwrap()
        );
    }

    #[test]
    fn words_and_overflow_are_non_finite_and_junk_is_invalid() {
        for word in [
            "nan",
            "inf",
            "-inf",
            "+Infinity",
            "ovf",
            "NaN",
            "-nan(ind)",
            "1.#INF",
            "-1.#IND",
            "1e400",
            "-1e999999999",
        ] {
            assert_eq!(parse_printed(word), Err(NumberError::NonFinite), "{word}");
        }
        for junk in [
            "", "-", "+", ".", "1.2.3", "e3", "1e", "1e+", "12a", "1 2", "0x10", "1_000", "--1",
            "\"", "\"\"", "1d3",
        ] {
            assert_eq!(parse_printed(junk), Err(NumberError::Invalid), "{junk:?}");
            assert!(junk.trim_matches('"').parse::<f64>().is_err(), "{junk:?}");
        }
    }
}
