//! The filter's start: all particles at the start pose by default, spread around it when
//! `initial_spread` asks (the paper's Table 5: particles "initialised randomly").

use egm_core::slam::{InitialSpread, Slam, SlamConfig};

fn config(sigma_xy: f64, sigma_theta: f64) -> SlamConfig {
    SlamConfig {
        particles: 2000,
        initial_spread: InitialSpread {
            sigma_xy,
            sigma_theta,
        },
        ..SlamConfig::default()
    }
}

#[test]
fn default_starts_every_particle_at_the_start_pose() {
    let s = Slam::new(config(0.0, 0.0)).expect("slam");
    assert!(s
        .particles()
        .iter()
        .all(|p| p.pose.x == 0.0 && p.pose.y == 0.0 && p.pose.theta == 0.0));
}

#[test]
fn spread_draws_the_requested_standard_deviations() {
    let s = Slam::new(config(0.3, 0.1)).expect("slam");
    let n = s.particles().len() as f64;
    let sd = |f: &dyn Fn(&egm_core::slam::Particle) -> f64| {
        let m = s.particles().iter().map(f).sum::<f64>() / n;
        (s.particles()
            .iter()
            .map(|p| (f(p) - m).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    };
    let (sx, sy, st) = (sd(&|p| p.pose.x), sd(&|p| p.pose.y), sd(&|p| p.pose.theta));
    // 2000 draws: the sample sd is within ~5 % of sigma (3.5 standard errors ~ 5.5 %).
    assert!(
        (sx - 0.3).abs() < 0.02 && (sy - 0.3).abs() < 0.02,
        "{sx} {sy}"
    );
    assert!((st - 0.1).abs() < 0.007, "{st}");
    // Same seed, same draw.
    let again = Slam::new(config(0.3, 0.1)).expect("slam");
    assert_eq!(again.particles()[7].pose, s.particles()[7].pose);
}

#[test]
fn negative_or_nan_spread_is_a_typed_error() {
    for (xy, th) in [(-0.1, 0.0), (0.0, f64::NAN), (f64::INFINITY, 0.0)] {
        let err = Slam::new(config(xy, th)).err().expect("refused");
        assert!(err.to_string().contains("initial_spread"), "{err}");
    }
}
