//! Numbers as text: [`num`], the one form every CSV column and text file of fmc prints
//! a number in.

/// A number as every CSV column prints it: rounded to 10 significant digits, then in the
/// shortest form that reads back as that rounded value (`7.748969`, not
/// `7.748968999999999`; `1.5e-7`, `2`); exponent form below 1e-5 and from 1e10 in
/// magnitude. Bounded (at most 17 characters) and round-trippable: parsing the text and
/// printing it again gives the same text.
pub fn num(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let r: f64 = format!("{x:.9e}").parse().unwrap_or(x);
    if (1e-5..1e10).contains(&r.abs()) {
        format!("{r}")
    } else {
        format!("{r:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short_and_read_back() {
        assert_eq!(num(7.748968999999999), "7.748969");
        assert_eq!(num(0.30000000000000004), "0.3");
        assert_eq!(num(2.0), "2");
        assert_eq!(num(-1.5e-7), "-1.5e-7");
        assert_eq!(num(1e300), "1e300");
        assert_eq!(num(0.0), "0");
        for x in [
            1.0 / 3.0,
            -123.456_789_012_3,
            6.02e23,
            1e-9,
            99_999.999_999_9,
        ] {
            let s = num(x);
            assert!(s.len() <= 17, "{s}");
            let back: f64 = s.parse().unwrap_or(f64::NAN);
            assert_eq!(num(back), s);
        }
    }
}
