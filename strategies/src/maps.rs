//! Figure builders the navigation strategies share: scalar maps (novelty,
//! uncertainty, cost bounds) and predicted paths over the imagery.

use alfd_framework::figure::{ColorMap, Figure, MapFigure, MapLayer, PALETTE, PathOverlay};
use alfd_framework::prelude::*;

/// A scalar map of row-major `values` over `shape`.
pub fn scalar(
    name: &str,
    title: &str,
    shape: Shape,
    values: Vec<f64>,
    colormap: ColorMap,
    log: bool,
    label: &str,
) -> Figure {
    Figure::Map(MapFigure {
        name: name.into(),
        title: title.into(),
        layer: MapLayer::Scalar { values: Grid::from_vec(shape, values), colormap, log, label: label.into() },
        paths: Vec::new(),
        legend: Vec::new(),
    })
}

/// `paths` drawn (with endpoints) over the imagery composite.
pub fn paths_over_imagery(name: &str, title: &str, view: &NavView, paths: Vec<Vec<Cell>>, legend: &str) -> Figure {
    let paths: Vec<PathOverlay> = paths
        .into_iter()
        .enumerate()
        .map(|(i, cells)| PathOverlay { cells, color: PALETTE[i % PALETTE.len()], endpoints: true })
        .collect();
    Figure::Map(MapFigure {
        name: name.into(),
        title: title.into(),
        layer: MapLayer::Rgb(view.rgb_composite()),
        paths,
        legend: vec![(PALETTE[0], legend.into())],
    })
}

/// Adds `paths` (one colour for all) to a map figure.
pub fn with_paths(fig: Figure, paths: &[Vec<Cell>], color: [u8; 3]) -> Figure {
    match fig {
        Figure::Map(mut m) => {
            m.paths.extend(paths.iter().map(|p| PathOverlay { cells: p.clone(), color, endpoints: true }));
            Figure::Map(m)
        }
        other => other,
    }
}
