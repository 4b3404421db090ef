//! The field checks every config's `validate` shares; each error names the field and its
//! value (as written: an f32 field prints as f32), so a bad parameter file points at the
//! line to fix.

use crate::error::{EgmError, Result};

/// Finite and > 0.
pub fn positive<V: Into<f64> + Copy + ToString>(field: &str, v: V) -> Result<()> {
    let x: f64 = v.into();
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(EgmError::invalid(field, v, "must be finite and > 0"))
    }
}

/// Finite and >= 0.
pub fn non_negative<V: Into<f64> + Copy + ToString>(field: &str, v: V) -> Result<()> {
    let x: f64 = v.into();
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(EgmError::invalid(field, v, "must be finite and >= 0"))
    }
}

/// In [0, 1].
pub fn unit<V: Into<f64> + Copy + ToString>(field: &str, v: V) -> Result<()> {
    if (0.0..=1.0).contains(&v.into()) {
        Ok(())
    } else {
        Err(EgmError::invalid(field, v, "must be in [0, 1]"))
    }
}

/// A probability strictly between 0 and 1.
pub fn open_unit<V: Into<f64> + Copy + ToString>(field: &str, v: V) -> Result<()> {
    let x: f64 = v.into();
    if x.is_finite() && x > 0.0 && x < 1.0 {
        Ok(())
    } else {
        Err(EgmError::invalid(field, v, "must be in (0, 1)"))
    }
}

/// A half-width of an angular window (rad): in [0, π].
pub fn half_angle(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && (0.0..=std::f64::consts::PI).contains(&v) {
        Ok(())
    } else {
        Err(EgmError::invalid(field, v, "must be in [0, π] (rad)"))
    }
}

/// A count between 1 and `max`.
pub fn count(field: &str, v: usize, max: usize) -> Result<()> {
    if (1..=max).contains(&v) {
        Ok(())
    } else {
        Err(EgmError::invalid(
            field,
            v,
            format!("must be between 1 and {max}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_check_names_the_field_and_value() {
        assert!(positive("a", 1e-9).is_ok());
        let e = positive("sim_time", 0.0)
            .expect_err("must be refused")
            .to_string();
        assert!(e.contains("sim_time") && e.contains("> 0"), "{e}");
        assert!(positive("a", f64::INFINITY).is_err());
        assert!(non_negative("a", 0.0).is_ok());
        assert!(non_negative("a", -0.1).is_err() && non_negative("a", f64::NAN).is_err());
        assert!(unit("a", 1.0).is_ok() && unit("a", 1.01).is_err() && unit("a", f64::NAN).is_err());
        assert!(open_unit("a", 0.5).is_ok() && open_unit("a", 1.0f32).is_err());
        assert!(count("n", 3, 3).is_ok());
        let e = count("n", 0, 3).expect_err("must be refused").to_string();
        assert!(e.contains("between 1 and 3"), "{e}");
    }
}
