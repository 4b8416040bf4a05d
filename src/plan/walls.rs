//! The walls of the plan: the domain's solid faces and the scene's `[[walls]]` (planes and
//! cylinders), each with its material and a label for messages.

use crate::plan::materials::MaterialTable;
use crate::scene::{FaceKind, Scene, WallSpec};
use crate::vec3::{self, Vec3};

/// A wall the particles collide with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WallGeometry {
    /// Plane through `point` with unit `normal` pointing into the particle side.
    Plane { point: Vec3, normal: Vec3 },
    /// Inside of a cylinder: axis through `point` along unit `axis`, radius, m.
    Cylinder {
        point: Vec3,
        axis: Vec3,
        radius: f64,
    },
}

/// Where a wall came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WallOrigin {
    /// A face of the domain box with `domain.faces` "wall": `axis` 0-2, `side` 0 (min) or
    /// 1 (max).
    DomainFace { axis: usize, side: usize },
    /// The scene's `[[walls]]` entry of this index.
    Scene(usize),
}

/// A wall with its material and where it came from (for messages).
#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    pub geometry: WallGeometry,
    pub material: u16,
    pub label: String,
    pub origin: WallOrigin,
}

/// The domain's wall faces (in axis order, min before max), then the `[[walls]]`.
pub fn walls(scene: &Scene, materials: &MaterialTable) -> Vec<Wall> {
    let wall_material = materials.index(scene.wall_material()).unwrap_or(0);
    let mut walls = Vec::new();
    let faces = scene.domain.faces.by_axis();
    let axis_names = ["x", "y", "z"];
    for (axis, sides) in faces.iter().enumerate() {
        for (side, kind) in sides.iter().enumerate() {
            if *kind != FaceKind::Wall {
                continue;
            }
            let mut normal = [0.0; 3];
            normal[axis] = if side == 0 { 1.0 } else { -1.0 };
            let point = if side == 0 {
                scene.domain.min
            } else {
                scene.domain.max
            };
            walls.push(Wall {
                geometry: WallGeometry::Plane { point, normal },
                material: wall_material,
                label: format!(
                    "domain.faces.{}_{}",
                    axis_names[axis],
                    if side == 0 { "min" } else { "max" }
                ),
                origin: WallOrigin::DomainFace { axis, side },
            });
        }
    }
    for (i, w) in scene.walls.iter().enumerate() {
        let (geometry, material) = match w {
            WallSpec::Plane {
                point,
                normal,
                material,
            } => (
                WallGeometry::Plane {
                    point: *point,
                    normal: vec3::normalize(*normal),
                },
                material,
            ),
            WallSpec::Cylinder {
                point,
                axis,
                radius,
                material,
            } => (
                WallGeometry::Cylinder {
                    point: *point,
                    axis: vec3::normalize(*axis),
                    radius: *radius,
                },
                material,
            ),
        };
        let material = material
            .as_deref()
            .and_then(|m| materials.index(m))
            .unwrap_or(wall_material);
        walls.push(Wall {
            geometry,
            material,
            label: format!("walls.{i}"),
            origin: WallOrigin::Scene(i),
        });
    }
    walls
}
