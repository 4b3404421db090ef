//! Integer ray traversal (Bresenham) between two cells.

/// Calls `f` for every cell from `(x0, y0)` up to, but not including, `(x1, y1)`.
#[inline]
pub fn for_each_cell_on_ray(x0: i32, y0: i32, x1: i32, y1: i32, mut f: impl FnMut(i32, i32)) {
    let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
    let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
    let (mut x, mut y, mut err) = (x0, y0, dx + dy);
    while x != x1 || y != y1 {
        f(x, y);
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
