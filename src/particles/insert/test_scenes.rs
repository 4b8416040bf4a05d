//! Test scenes of the insertion tests: two materials in a 0.1 m box, with the groups a
//! test appends, and the checks they share (no overlap, inside a region).

use crate::particles::InitialParticles;
use crate::scene::{Region, Scene, SceneError};
use crate::vec3;
use std::path::Path;

pub const BASE: &str = r#"
[scene]
name = "insert"
duration = 0.1
[domain]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.1]
[materials.glass]
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.9
[materials.steel]
density = 7800.0
youngs_modulus = 2e11
poisson_ratio = 0.3
restitution = 0.9
"#;

pub fn scene_at(dir: &Path, groups: &str) -> Scene {
    let text = format!("{BASE}{groups}");
    crate::scene::from_str(&text, &dir.join("scene.toml"), &[]).unwrap_or_else(|e| panic!("{e}"))
}

pub fn scene(groups: &str) -> Scene {
    scene_at(Path::new("."), groups)
}

pub fn assert_no_overlap(p: &InitialParticles) {
    for i in 0..p.len() {
        for j in 0..i {
            let d = vec3::norm(vec3::sub(p.position[i], p.position[j]));
            assert!(
                d >= p.radius[i] + p.radius[j],
                "particles {i} and {j} overlap"
            );
        }
    }
}

pub fn assert_inside(p: &InitialParticles, region: Region) {
    for (x, r) in p.position.iter().zip(&p.radius) {
        for a in 0..3 {
            assert!(
                x[a] - r >= region.min[a] && x[a] + r <= region.max[a],
                "{x:?} r {r} outside"
            );
        }
    }
}

pub fn message(e: SceneError) -> String {
    e.to_string()
}
