//! Outputs are checked finite before they are written or handed back: a NaN or an infinity in
//! weights, handles, ranges or deformed vertices would otherwise travel silently into files and
//! scenes.

use crate::{Error, Result};

/// Ok when every value is finite; else an error naming `what`.
pub fn check<'a>(what: &str, values: impl IntoIterator<Item = &'a f64>) -> Result<()> {
    match values.into_iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(at) => Err(Error::NotFinite(format!("{what} hold NaN or infinite values (the first at entry {at})"))),
    }
}

/// `check` over points.
pub fn check_points(what: &str, points: &[[f64; 3]]) -> Result<()> {
    check(what, points.as_flattened())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_the_output_and_the_entry() {
        assert!(check("weights", &[0.0, 1.0]).is_ok());
        let e = check_points("deformed vertices", &[[0.0; 3], [1.0, f64::NAN, 0.0]]).unwrap_err();
        assert_eq!(e.to_string(), "deformed vertices hold NaN or infinite values (the first at entry 4)");
    }
}
