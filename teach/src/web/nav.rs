//! Navigation at the teaching page: imagery, waypoints, grid paths.
//!
//! The page gets the world's RGB composite ([`NavView::rgb_composite`]: the
//! feature bands the learner sees, never the hidden cost) as base64 RGB
//! bytes, row-major, and the no-data mask. An answer is
//! `{"waypoints": [[row, col], …]}`: the server joins start, waypoints and
//! goal with [`rasterise`] into an 8-connected path and refuses waypoints
//! outside the grid and paths over cells without data.
//!
//! A freehand answer is `{"trace": [[row, col], …]}`, the cells under the
//! pointer while it was dragged in draw mode. [`trace_path`] snaps its
//! first cell to the start and its last to the goal (refusing a trace that
//! begins or ends more than [`SNAP_CELLS`] cells away), joins consecutive
//! cells with [`line()`], and cuts every loop (a cell visited twice keeps
//! only its first visit), so the path is simple and 8-connected.

use super::WebDomain;
use alfd_framework::grid::Cell;
use alfd_nav::{Demonstration, NavView, Navigation, PathQuery};
use serde_json::{Value, json};

/// The most waypoints one answer may have.
pub const MAX_WAYPOINTS: usize = 10_000;

/// The cells of the straight line from `a` to `b` (Bresenham, with
/// diagonal steps: consecutive cells are 8-neighbours), both ends included.
pub fn line(a: Cell, b: Cell) -> Vec<Cell> {
    let (mut x, mut y) = (i64::from(a.col), i64::from(a.row));
    let (x1, y1) = (i64::from(b.col), i64::from(b.row));
    let (dx, dy) = ((x1 - x).abs(), -(y1 - y).abs());
    let (sx, sy) = (if x < x1 { 1 } else { -1 }, if y < y1 { 1 } else { -1 });
    let mut err = dx + dy;
    let mut out = Vec::with_capacity((dx.max(-dy) + 1) as usize);
    loop {
        // x, y stay between the two ends' coordinates, which are u32
        out.push(Cell::new(y as u32, x as u32));
        if x == x1 && y == y1 {
            return out;
        }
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

/// The 8-connected path from `points[0]` through every point to the last:
/// straight lines between consecutive points, each cell once where two
/// lines meet.
pub fn rasterise(points: &[Cell]) -> Vec<Cell> {
    let mut path: Vec<Cell> = points.first().copied().into_iter().collect();
    for w in points.windows(2) {
        path.extend(line(w[0], w[1]).into_iter().skip(1));
    }
    path
}

/// How far (Chebyshev, in cells) a freehand trace may begin from the start
/// and end from the goal.
pub const SNAP_CELLS: u32 = 3;

/// `path` without its loops: where a cell comes again, the cells since its
/// first visit are cut. Consecutive cells stay 8-neighbours.
pub fn without_loops(path: &[Cell]) -> Vec<Cell> {
    let mut out: Vec<Cell> = Vec::with_capacity(path.len());
    let mut at = std::collections::HashMap::new();
    for &c in path {
        if let Some(&i) = at.get(&c) {
            for gone in out.drain(i + 1..) {
                at.remove(&gone);
            }
        } else {
            at.insert(c, out.len());
            out.push(c);
        }
    }
    out
}

/// The path of a freehand trace from `start` to `goal`: first and last cell
/// snapped to them (or an error naming how far off they are), consecutive
/// cells joined by straight lines, loops cut.
pub fn trace_path(trace: &[Cell], start: Cell, goal: Cell) -> Result<Vec<Cell>, String> {
    let (Some(&first), Some(&last)) = (trace.first(), trace.last()) else {
        return Err("field `trace`: empty; in draw mode, press on S and drag to G".into());
    };
    for (end, cell, name) in [(first, start, "begins"), (last, goal, "ends")] {
        let d = end.chebyshev(cell);
        if d > SNAP_CELLS {
            let (mark, at) = if name == "begins" { ("S", "start on S") } else { ("G", "end on G") };
            return Err(format!(
                "field `trace`: the trace {name} at row {}, col {}, {d} cells from {mark} (at most {SNAP_CELLS}); {at}",
                end.row, end.col
            ));
        }
    }
    let mut points = vec![start];
    if trace.len() > 2 {
        points.extend_from_slice(&trace[1..trace.len() - 1]);
    }
    points.push(goal);
    Ok(without_loops(&rasterise(&points)))
}

/// The `[row, col]` cells of answer field `field` (at most [`MAX_WAYPOINTS`]).
fn cells(answer: &Value, field: &str, rows: usize, cols: usize) -> Result<Vec<Cell>, String> {
    let list = answer
        .get(field)
        .and_then(Value::as_array)
        .ok_or_else(|| format!("field `{field}`: missing or not a list of [row, col] pairs"))?;
    if list.len() > MAX_WAYPOINTS {
        return Err(format!("field `{field}`: {} cells, at most {MAX_WAYPOINTS}", list.len()));
    }
    list.iter()
        .enumerate()
        .map(|(i, w)| {
            let pair = w.as_array().filter(|p| p.len() == 2).and_then(|p| Some((p[0].as_u64()?, p[1].as_u64()?)));
            match pair {
                Some((r, c)) if (r as usize) < rows && (c as usize) < cols => Ok(Cell::new(r as u32, c as u32)),
                Some((r, c)) => {
                    Err(format!("field `{field}`, item {}: row {r}, col {c} is outside the {rows}x{cols} grid", i + 1))
                }
                None => Err(format!("field `{field}`, item {}: {w} is not a [row, col] pair of cell numbers", i + 1)),
            }
        })
        .collect()
}

/// The waypoints of a page answer `{"waypoints": [[row, col], …]}`.
fn waypoints(answer: &Value, rows: usize, cols: usize) -> Result<Vec<Cell>, String> {
    cells(answer, "waypoints", rows, cols)
}

/// The path of a page answer: start, waypoints, goal rasterised (or a
/// freehand `trace`, [`trace_path`]), and checked.
pub fn path_of(view: &NavView, query: &PathQuery, answer: &Value) -> Result<Vec<Cell>, String> {
    let shape = view.shape();
    let path = if answer.get("trace").is_some() {
        trace_path(&cells(answer, "trace", shape.rows, shape.cols)?, query.start, query.goal)?
    } else {
        let mut points = vec![query.start];
        points.extend(waypoints(answer, shape.rows, shape.cols)?);
        points.push(query.goal);
        rasterise(&points)
    };
    if let Some(c) = path.iter().find(|&&c| view.features.is_nodata(shape.index(c))) {
        return Err(format!("the path crosses row {}, col {}, which has no data; go around it", c.row, c.col));
    }
    Ok(path)
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], chunk.get(1).copied().unwrap_or(0), chunk.get(2).copied().unwrap_or(0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ABC[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

impl WebDomain for Navigation {
    const SCRIPT: &'static str = include_str!("assets/nav.js");

    fn world_json(view: &NavView) -> Value {
        let shape = view.shape();
        let rgb: Vec<u8> = view.rgb_composite().as_slice().iter().flatten().copied().collect();
        let nodata = view.features.nodata().map(|m| base64(&m.iter().map(|&b| u8::from(b)).collect::<Vec<_>>()));
        json!({
            "domain": "navigation",
            "rows": shape.rows,
            "cols": shape.cols,
            "cell_size_m": view.cell_size_m,
            "bands": view.features.names(),
            "rgb": base64(&rgb),
            "nodata": nodata,
        })
    }

    fn preview(view: &NavView, query: &PathQuery, answer: &Value) -> Result<Value, String> {
        let path = path_of(view, query, answer)?;
        Ok(json!({ "path": path.iter().map(|c| [c.row, c.col]).collect::<Vec<_>>(), "cells": path.len() }))
    }

    fn parse(view: &NavView, query: &PathQuery, answer: &Value) -> Result<Demonstration, String> {
        Ok(Demonstration { query: *query, path: path_of(view, query, answer)? })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_8_connected_from_end_to_end() {
        let ends = [(0, 0), (0, 9), (9, 0), (3, 7), (7, 3), (5, 5), (12, 1), (1, 12), (9, 9), (0, 4)];
        for &(r0, c0) in &ends {
            for &(r1, c1) in &ends {
                let (a, b) = (Cell::new(r0, c0), Cell::new(r1, c1));
                let l = line(a, b);
                assert_eq!((l[0], l[l.len() - 1]), (a, b));
                assert_eq!(l.len() as u32, a.chebyshev(b) + 1, "{a:?} -> {b:?}: one cell per step");
                assert!(l.windows(2).all(|w| w[0].chebyshev(w[1]) == 1), "{a:?} -> {b:?}: {l:?}");
            }
        }
        assert_eq!(line(Cell::new(0, 0), Cell::new(2, 4)).len(), 5);
    }

    #[test]
    fn rasterise_joins_waypoints_without_repeating_them() {
        let p = rasterise(&[Cell::new(0, 0), Cell::new(0, 3), Cell::new(3, 3), Cell::new(3, 3)]);
        assert_eq!(p.len(), 7);
        assert!(p.windows(2).all(|w| w[0].chebyshev(w[1]) == 1));
        assert_eq!(rasterise(&[Cell::new(1, 1)]), vec![Cell::new(1, 1)]);
    }

    #[test]
    fn a_freehand_trace_snaps_to_its_ends_and_loses_its_loops() {
        let (s, g) = (Cell::new(0, 0), Cell::new(0, 8));
        // begins 1 off S, skips cells, doubles back over (0, 4)..(0, 3), ends 2 off G
        let trace = [(1, 1), (0, 4), (0, 3), (0, 5), (2, 7)].map(|(r, c)| Cell::new(r, c));
        let p = trace_path(&trace, s, g).unwrap();
        assert_eq!((p[0], p[p.len() - 1]), (s, g));
        assert!(p.windows(2).all(|w| w[0].chebyshev(w[1]) == 1), "{p:?}");
        let mut seen = p.clone();
        seen.sort_by_key(|c| (c.row, c.col));
        seen.dedup();
        assert_eq!(seen.len(), p.len(), "no cell twice: {p:?}");
        let e = trace_path(&[Cell::new(5, 5), Cell::new(0, 8)], s, g).unwrap_err();
        assert!(e.contains("begins at row 5, col 5, 5 cells from S"), "{e}");
        let e = trace_path(&[Cell::new(0, 0), Cell::new(0, 2)], s, g).unwrap_err();
        assert!(e.contains("ends at row 0, col 2, 6 cells from G"), "{e}");
        assert!(trace_path(&[], s, g).unwrap_err().contains("empty"));
        let a = [(0, 0), (0, 1), (0, 2), (0, 1), (1, 1)].map(|(r, c)| Cell::new(r, c));
        assert_eq!(without_loops(&a), [(0, 0), (0, 1), (1, 1)].map(|(r, c)| Cell::new(r, c)));
    }

    #[test]
    fn base64_matches_rfc_4648() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn malformed_waypoints_are_named() {
        let e = waypoints(&json!({"waypoints": [[1, 2], [3, 99]]}), 10, 10).unwrap_err();
        assert!(e.contains("item 2") && e.contains("outside the 10x10 grid"), "{e}");
        let e = waypoints(&json!({"waypoints": [[1, -2]]}), 10, 10).unwrap_err();
        assert!(e.contains("item 1") && e.contains("[1,-2]"), "{e}");
        assert!(waypoints(&json!({"path": []}), 10, 10).unwrap_err().contains("field `waypoints`"));
        assert_eq!(waypoints(&json!({"waypoints": []}), 10, 10).unwrap(), vec![]);
    }
}
