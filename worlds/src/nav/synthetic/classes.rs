//! The terrain classes of `synthetic-terrain` and their signatures.

use alfd_framework::figure::Rgb;

/// One terrain class: its name, display colour and what the sensors see.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerrainClass {
    /// snake_case name (`road`, `short_grass`, ...), as used in the expert's cost table.
    pub name: &'static str,
    /// Display colour in class-map figures.
    pub color: Rgb,
    /// Summer multispectral reflectance (red, green, blue, near infrared), 0–1.
    pub ms: [f32; 4],
    /// Autumn colour-photo reflectance (red, green, blue), 0–1, before the
    /// second sensor's gain and gamma.
    pub rgb2: [f32; 3],
    /// Height of what stands on the ground (vegetation, roofs), metres.
    pub height_m: f32,
    /// Relative amplitude of fine texture (tree crowns and their shadows).
    pub texture: f32,
}

/// Road (paved and gravel; bridges over water are road too).
pub const ROAD: u8 = 0;
/// Mown or grazed short grass (lawns, road verges, meadows).
pub const SHORT_GRASS: u8 = 1;
/// Tall grass.
pub const TALL_GRASS: u8 = 2;
/// Bushes and shrubs (forest fringes, thickets).
pub const BUSHES: u8 = 3;
/// Bare sand (dry patches, river point bars).
pub const SAND: u8 = 4;
/// Open water (the river and ponds).
pub const WATER: u8 = 5;
/// Broadleaf (deciduous) trees.
pub const DECIDUOUS: u8 = 6;
/// Needleleaf (conifer) trees.
pub const CONIFER: u8 = 7;
/// Buildings.
pub const BUILDING: u8 = 8;
/// Burned ground of controlled burns.
pub const BURNED: u8 = 9;

/// All classes, indexed by the class codes above.
pub const CLASSES: [TerrainClass; 10] = [
    TerrainClass {
        name: "road",
        color: [96, 96, 96],
        ms: [0.17, 0.17, 0.17, 0.21],
        rgb2: [0.19, 0.19, 0.18],
        height_m: 0.0,
        texture: 0.03,
    },
    TerrainClass {
        name: "short_grass",
        color: [152, 204, 92],
        ms: [0.07, 0.125, 0.05, 0.42],
        rgb2: [0.11, 0.15, 0.06],
        height_m: 0.05,
        texture: 0.05,
    },
    TerrainClass {
        name: "tall_grass",
        color: [206, 196, 96],
        ms: [0.095, 0.125, 0.06, 0.36],
        rgb2: [0.22, 0.19, 0.09],
        height_m: 0.6,
        texture: 0.09,
    },
    TerrainClass {
        name: "bushes",
        color: [122, 150, 64],
        ms: [0.055, 0.09, 0.04, 0.32],
        rgb2: [0.12, 0.11, 0.06],
        height_m: 1.6,
        texture: 0.2,
    },
    TerrainClass {
        name: "sand",
        color: [236, 214, 160],
        ms: [0.25, 0.22, 0.16, 0.32],
        rgb2: [0.28, 0.25, 0.18],
        height_m: 0.0,
        texture: 0.04,
    },
    TerrainClass {
        name: "water",
        color: [48, 100, 200],
        ms: [0.03, 0.05, 0.07, 0.02],
        rgb2: [0.04, 0.06, 0.08],
        height_m: 0.0,
        texture: 0.02,
    },
    TerrainClass {
        name: "deciduous_trees",
        color: [40, 132, 44],
        ms: [0.04, 0.085, 0.03, 0.46],
        rgb2: [0.2, 0.11, 0.04],
        height_m: 14.0,
        texture: 0.26,
    },
    TerrainClass {
        name: "conifer_trees",
        color: [18, 78, 52],
        ms: [0.03, 0.055, 0.03, 0.27],
        rgb2: [0.045, 0.07, 0.045],
        height_m: 18.0,
        texture: 0.3,
    },
    TerrainClass {
        name: "building",
        color: [200, 56, 48],
        ms: [0.25, 0.2, 0.18, 0.28],
        rgb2: [0.25, 0.2, 0.18],
        height_m: 7.0,
        texture: 0.03,
    },
    TerrainClass {
        name: "burned",
        color: [58, 40, 36],
        ms: [0.045, 0.04, 0.035, 0.08],
        rgb2: [0.07, 0.06, 0.05],
        height_m: 0.1,
        texture: 0.12,
    },
];

/// Roof colours (reflectance red, green, blue, NIR): tiles, grey, dark, metal, brown.
pub const ROOFS: [[f32; 4]; 5] = [
    [0.3, 0.13, 0.09, 0.32],
    [0.24, 0.24, 0.25, 0.27],
    [0.1, 0.1, 0.11, 0.12],
    [0.42, 0.43, 0.44, 0.45],
    [0.2, 0.14, 0.1, 0.24],
];

/// True for the vegetated classes (a controlled burn can take them).
pub fn is_vegetation(k: u8) -> bool {
    matches!(k, SHORT_GRASS | TALL_GRASS | BUSHES | DECIDUOUS | CONIFER)
}
