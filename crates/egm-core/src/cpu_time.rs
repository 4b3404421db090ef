//! This thread's CPU time, for the per-part profiles that a run reports (the navigator's
//! [`crate::planning::NavCpu`]): unlike wall time it does not count the time other
//! processes on a shared machine hold the core. POSIX `clock_gettime` with
//! `CLOCK_THREAD_CPUTIME_ID`; elsewhere (or if that clock fails) wall time.

use std::time::Instant;

/// Seconds of CPU time this thread has used, if the platform has a thread clock.
#[cfg(unix)]
pub fn thread_cpu_seconds() -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime only writes the timespec we own.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

#[cfg(not(unix))]
pub fn thread_cpu_seconds() -> Option<f64> {
    None
}

/// A stopwatch on this thread's CPU time (wall time without a thread clock).
#[derive(Debug, Clone, Copy)]
pub struct ThreadClock {
    cpu: Option<f64>,
    wall: Instant,
}

impl ThreadClock {
    pub fn start() -> Self {
        ThreadClock {
            cpu: thread_cpu_seconds(),
            wall: Instant::now(),
        }
    }

    /// Seconds since [`Self::start`].
    pub fn elapsed(&self) -> f64 {
        match (self.cpu, thread_cpu_seconds()) {
            (Some(a), Some(b)) => (b - a).max(0.0),
            _ => self.wall.elapsed().as_secs_f64(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_work_done_on_this_thread() {
        let clock = ThreadClock::start();
        let mut x = 0u64;
        for i in 0..20_000_000u64 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(i);
        }
        std::hint::black_box(x);
        let t = clock.elapsed();
        assert!(t > 0.0 && t < 60.0, "{t}");
    }
}
