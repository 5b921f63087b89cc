//! Text to numbers: the data block of a text motion file (BVH's MOTION rows), parsed while the GIL is
//! released, so that files read on threads in parallel.
//!
//! Why by hand: numpy's `fromstring` holds the GIL and no small crate does more than the standard
//! library's `f64::from_str` (correctly rounded, Eisel-Lemire) does here.

/// Append the ASCII-whitespace-separated decimal numbers of `text` to `out`; `false` at the first token
/// that is not one (then `out` holds the numbers before it).
pub fn parse_numbers(text: &str, out: &mut Vec<f64>) -> bool {
    for token in text.split_ascii_whitespace() {
        match token.parse::<f64>() {
            Ok(v) => out.push(v),
            Err(_) => return false,
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_as_numpy_reads_them() {
        let mut out = Vec::new();
        assert!(parse_numbers(" 1 -2.5\t3e2\r\n.5 5. +7 -0.0 1E-3\n", &mut out));
        assert_eq!(out, vec![1.0, -2.5, 300.0, 0.5, 5.0, 7.0, -0.0, 0.001]);
        assert!(parse_numbers("", &mut out));
    }

    #[test]
    fn a_glued_or_bad_token_stops_the_parse() {
        let mut out = Vec::new();
        assert!(!parse_numbers("1 0.0-7.5 3", &mut out));
        assert_eq!(out, vec![1.0]);
        assert!(!parse_numbers("1 x", &mut Vec::new()));
    }
}
