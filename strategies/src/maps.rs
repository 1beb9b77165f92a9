//! Figure builders the navigation strategies share: scalar maps (novelty,
//! uncertainty, cost bounds) and predicted paths over the imagery.

use alfd_framework::figure::{ColorMap, Figure, MapFigure, MapLayer, PathOverlay};
use alfd_nav::prelude::*;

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

/// Colour of the training paths on strategy maps (cyan: apart from the
/// imagery's greens and browns, the river's dark blue and the colour maps).
pub const TRAINING: [u8; 3] = [0, 210, 255];
/// Colour of the chosen queries' predicted paths on strategy maps.
pub const CHOSEN: [u8; 3] = [255, 30, 120];

/// The training paths (cyan) and the chosen queries' predicted paths
/// (magenta, with endpoints) over the imagery composite, with a legend.
pub fn paths_over_imagery(
    name: &str,
    title: &str,
    view: &NavView,
    training: &NavDataset,
    chosen: Vec<Vec<Cell>>,
) -> Figure {
    let fig = Figure::Map(MapFigure {
        name: name.into(),
        title: title.into(),
        layer: MapLayer::Rgb(view.rgb_composite()),
        paths: Vec::new(),
        legend: Vec::new(),
    });
    training_and_chosen(fig, training, &chosen)
}

/// Adds the training paths (cyan, no endpoints) and the chosen paths
/// (magenta, with endpoints) to a map figure, with legend entries.
pub fn training_and_chosen(fig: Figure, training: &NavDataset, chosen: &[Vec<Cell>]) -> Figure {
    let train: Vec<Vec<Cell>> = training.demos.iter().map(|d| d.path.clone()).collect();
    let fig = with_labelled_paths(fig, &train, TRAINING, false, &format!("training paths ({})", train.len()));
    with_labelled_paths(fig, chosen, CHOSEN, true, &format!("chosen queries, predicted paths ({})", chosen.len()))
}

/// Adds `paths` (one colour for all, endpoints marked) to a map figure.
pub fn with_paths(fig: Figure, paths: &[Vec<Cell>], color: [u8; 3]) -> Figure {
    match fig {
        Figure::Map(mut m) => {
            m.paths.extend(paths.iter().map(|p| PathOverlay { cells: p.clone(), color, endpoints: true }));
            Figure::Map(m)
        }
        other => other,
    }
}

/// Adds `paths` in one colour with a legend entry `label` (none when `paths` is empty).
pub fn with_labelled_paths(fig: Figure, paths: &[Vec<Cell>], color: [u8; 3], endpoints: bool, label: &str) -> Figure {
    match fig {
        Figure::Map(mut m) => {
            if !paths.is_empty() {
                m.paths.extend(paths.iter().map(|p| PathOverlay { cells: p.clone(), color, endpoints }));
                m.legend.push((color, label.to_string()));
            }
            Figure::Map(m)
        }
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_nav::test_utils::two_terrain_scene;

    #[test]
    fn imagery_figure_has_both_path_sets_and_a_legend() {
        let scene = two_terrain_scene(Shape::new(12, 12));
        let demo = |r| Demonstration {
            query: PathQuery::new(Cell::new(r, 0), Cell::new(r, 2)),
            path: (0..3).map(|c| Cell::new(r, c)).collect(),
        };
        let data = NavDataset { demos: vec![demo(1), demo(4)] };
        let chosen = vec![vec![Cell::new(9, 9), Cell::new(10, 10)]];
        let Figure::Map(m) = paths_over_imagery("q", "t", &scene.view, &data, chosen) else { panic!("a map") };
        assert_eq!(m.paths.len(), 3);
        assert_eq!(m.paths.iter().filter(|p| p.color == TRAINING && !p.endpoints).count(), 2);
        assert_eq!(m.paths.iter().filter(|p| p.color == CHOSEN && p.endpoints).count(), 1);
        assert_eq!(m.legend.len(), 2);
        let Figure::Map(m) = paths_over_imagery("q", "t", &scene.view, &NavDataset::default(), Vec::new()) else {
            panic!("a map")
        };
        assert!(m.paths.is_empty() && m.legend.is_empty());
    }
}
