//! Integer ray traversal (Bresenham) between two cells: the one ray caster of the SLAM
//! grids, the submaps and the costmap's clearing.

/// The cells from `(x0, y0)` to `(x1, y1)`, 8-connected, in order; the end cell is
/// included or not as asked.
#[derive(Debug, Clone)]
pub struct Ray {
    x: i64,
    y: i64,
    x1: i64,
    y1: i64,
    dx: i64,
    dy: i64,
    /// Step direction along x and y (−1 where the coordinate does not grow).
    pub sx: i64,
    pub sy: i64,
    err: i64,
    include_end: bool,
    done: bool,
}

impl Ray {
    pub fn new(x0: i64, y0: i64, x1: i64, y1: i64, include_end: bool) -> Self {
        let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
        Ray {
            x: x0,
            y: y0,
            x1,
            y1,
            dx,
            dy,
            sx: if x0 < x1 { 1 } else { -1 },
            sy: if y0 < y1 { 1 } else { -1 },
            err: dx + dy,
            include_end,
            done: false,
        }
    }
}

impl Iterator for Ray {
    type Item = (i64, i64);

    #[inline]
    fn next(&mut self) -> Option<(i64, i64)> {
        if self.done {
            return None;
        }
        let cell = (self.x, self.y);
        if self.x == self.x1 && self.y == self.y1 {
            self.done = true;
            return self.include_end.then_some(cell);
        }
        let e2 = 2 * self.err;
        if e2 >= self.dy {
            self.err += self.dy;
            self.x += self.sx;
        }
        if e2 <= self.dx {
            self.err += self.dx;
            self.y += self.sy;
        }
        Some(cell)
    }
}

/// Where a beam from `origin` to `end` starts clearing free space when the sensor vouches
/// only for what lies at least `clear_from` (m) from it (a tilted depth camera sees the
/// floor band only from some distance out): the point that far along the beam, `origin`
/// itself for `clear_from` ≤ 0, and `None` when the beam is no longer than that.
#[inline]
pub fn clear_start(origin: (f64, f64), end: (f64, f64), clear_from: f64) -> Option<(f64, f64)> {
    if clear_from <= 0.0 {
        return Some(origin);
    }
    let (dx, dy) = (end.0 - origin.0, end.1 - origin.1);
    let len = dx.hypot(dy);
    if len <= clear_from {
        return None;
    }
    let f = clear_from / len;
    Some((origin.0 + f * dx, origin.1 + f * dy))
}

/// Calls `f` for every cell from `(x0, y0)` up to, but not including, `(x1, y1)`.
#[inline]
pub fn for_each_cell_on_ray(x0: i32, y0: i32, x1: i32, y1: i32, mut f: impl FnMut(i32, i32)) {
    for (x, y) in Ray::new(x0.into(), y0.into(), x1.into(), y1.into(), false) {
        f(x as i32, y as i32);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clearing_starts_that_far_along_the_beam() {
        assert_eq!(clear_start((1.0, 2.0), (4.0, 6.0), 0.0), Some((1.0, 2.0)));
        let (x, y) = clear_start((1.0, 2.0), (4.0, 6.0), 2.5).expect("longer than 2.5 m");
        assert!((x - 2.5).abs() < 1e-12 && (y - 4.0).abs() < 1e-12);
        assert_eq!(clear_start((1.0, 2.0), (4.0, 6.0), 5.0), None);
        assert_eq!(clear_start((1.0, 2.0), (4.0, 6.0), 7.0), None);
    }

    #[test]
    fn ray_visits_connected_cells_and_stops_before_end() {
        let mut cells = Vec::new();
        for_each_cell_on_ray(0, 0, 5, -3, |x, y| cells.push((x, y)));
        assert_eq!(cells.first(), Some(&(0, 0)));
        assert!(!cells.contains(&(5, -3)));
        for w in cells.windows(2) {
            assert!((w[0].0 - w[1].0).abs() <= 1 && (w[0].1 - w[1].1).abs() <= 1);
        }
        assert_eq!(cells.len(), 5);
    }

    #[test]
    fn ray_with_its_end_adds_exactly_the_end_cell() {
        for (x1, y1) in [(5, -3), (0, 0), (-4, 7), (3, 3), (0, -6)] {
            let without: Vec<_> = Ray::new(0, 0, x1, y1, false).collect();
            let with: Vec<_> = Ray::new(0, 0, x1, y1, true).collect();
            assert_eq!(with.len(), without.len() + 1);
            assert_eq!(&with[..without.len()], &without[..]);
            assert_eq!(with.last(), Some(&(x1, y1)));
            assert_eq!(without.len() as i64, x1.abs().max(y1.abs()));
        }
    }
}
