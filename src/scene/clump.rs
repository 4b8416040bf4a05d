//! `[[clumps]]`: rigid clumps of spheres. One entry is a template (its member spheres in
//! the clump's own frame) and its insertion (how many, where, with which seed): the clumps
//! are placed at random, non-overlapping, each with a random orientation (or all as
//! written). This module owns the serde types and their validation (finite offsets and
//! diameters, members in one connected body, no member inside another); the rigid-body
//! mechanics are the particle side's.

use super::names::{named_enum, unknown_name_message};
use super::validate::checker::Checker;
use super::{Region, Scene, SceneError, Vec3};
use serde::{Deserialize, Serialize};

named_enum!(
    /// How inserted clumps are oriented (LIGGGHTS' `fix insert` `orientation random` or
    /// `template`).
    ClumpOrientation, "clump orientation", default = Random, {
        /// Each clump at a random orientation, uniform over rotations.
        Random => "random",
        /// Every clump as its members are written (`members.offset` in the domain's axes).
        Template => "template",
    }
);

/// Overlap of two members as a fraction of the smaller radius above which they are taken to
/// touch; the gap tolerated between "touching" members written with a few digits.
pub const TOUCH_TOLERANCE: f64 = 1e-6;

/// One member sphere of a clump template.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MemberSpec {
    /// Centre of the member in the template's frame, m (any origin: the centre of mass is
    /// computed).
    pub offset: Vec3,
    /// Diameter, m, > 0.
    pub diameter: f64,
}

/// `[[clumps]]`: a rigid clump template and its random insertion.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ClumpSpec {
    /// Name, for `fluidize check` and messages.
    pub name: String,
    /// Material of every member.
    pub material: String,
    /// At least one member sphere; together they must form one connected body.
    pub members: Vec<MemberSpec>,
    /// How many clumps to insert. Default 1.
    #[serde(default = "default_count")]
    pub count: usize,
    /// Insertion region (every member inside it). Default: the whole domain.
    #[serde(default)]
    pub region: Option<Region>,
    /// Seed of the random positions and orientations. Default 1.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Initial velocity of every clump, m/s. Default zero.
    #[serde(default)]
    pub velocity: Vec3,
    /// Initial angular velocity of every clump, rad/s (space frame). Default zero.
    #[serde(default)]
    pub angular_velocity: Vec3,
    /// `random` (default) or `template`.
    #[serde(default)]
    pub orientation: ClumpOrientation,
}

fn default_count() -> usize {
    1
}
fn default_seed() -> u64 {
    1
}

fn vec_text(v: Vec3) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}

/// Checks every `[[clumps]]` entry; errors name the key, the value and what is valid.
pub fn validate(scene: &Scene) -> Result<(), SceneError> {
    let c = Checker::new(scene);
    for (k, clump) in scene.clumps.iter().enumerate() {
        let key = format!("clumps.{k}");
        if !scene.materials.contains_key(&clump.material) {
            let known: Vec<&str> = scene.materials.keys().map(String::as_str).collect();
            return Err(c.fail(
                &format!("{key}.material"),
                format!("\"{}\"", clump.material),
                format!("a material of [materials]: {}", known.join(", ")),
            ));
        }
        if clump.members.is_empty() {
            return Err(c.fail(
                &format!("{key}.members"),
                "[]".into(),
                "at least one member { offset = [x, y, z], diameter = d }",
            ));
        }
        for (i, m) in clump.members.iter().enumerate() {
            if !(m.diameter.is_finite() && m.diameter > 0.0) {
                return Err(c.fail(
                    &format!("{key}.members.{i}.diameter"),
                    m.diameter.to_string(),
                    "a finite diameter > 0 m",
                ));
            }
            if m.offset.iter().any(|x| !x.is_finite()) {
                return Err(c.fail(
                    &format!("{key}.members.{i}.offset"),
                    vec_text(m.offset),
                    "three finite numbers, m",
                ));
            }
        }
        member_geometry(&c, &key, &clump.members)?;
        for (name, v) in [
            ("velocity", clump.velocity),
            ("angular_velocity", clump.angular_velocity),
        ] {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(c.fail(
                    &format!("{key}.{name}"),
                    vec_text(v),
                    "three finite numbers",
                ));
            }
        }
        if let Some(r) = &clump.region {
            for a in 0..3 {
                if !(r.min[a].is_finite() && r.max[a].is_finite() && r.min[a] < r.max[a]) {
                    return Err(c.fail(
                        &format!("{key}.region"),
                        format!("min {} max {}", vec_text(r.min), vec_text(r.max)),
                        "finite corners with min < max on every axis",
                    ));
                }
            }
        }
        let faces = scene.domain.faces.by_axis();
        if faces.iter().flatten().any(|f| *f != super::FaceKind::Wall) {
            return Err(c.fail(
                &key,
                format!("\"{}\"", clump.name),
                "clumps need every domain face to be a wall (periodic and open faces are not \
                 implemented for clumps)",
            ));
        }
        if scene.dem.frozen {
            return Err(c.fail(
                "dem.frozen",
                "true".into(),
                "false: frozen particles are not implemented with [[clumps]]",
            ));
        }
    }
    let mut names: Vec<&str> = scene.clumps.iter().map(|c| c.name.as_str()).collect();
    names.sort_unstable();
    if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
        return Err(c.fail(
            "clumps.name",
            format!("\"{}\"", w[0]),
            "a name used by one clump template only",
        ));
    }
    Ok(())
}

/// Members must not lie inside one another, and the touch/overlap graph must connect all of
/// them (a clump is one rigid body, not several held together by nothing).
fn member_geometry(c: &Checker, key: &str, members: &[MemberSpec]) -> Result<(), SceneError> {
    let n = members.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for i in 0..n {
        for j in i + 1..n {
            let (a, b) = (&members[i], &members[j]);
            let d = crate::vec3::norm(crate::vec3::sub(a.offset, b.offset));
            let (ra, rb) = (0.5 * a.diameter, 0.5 * b.diameter);
            if d + ra.min(rb) <= ra.max(rb) {
                let (inner, outer) = if ra <= rb { (i, j) } else { (j, i) };
                return Err(c.fail(
                    &format!("{key}.members.{inner}"),
                    format!(
                        "offset {} diameter {}",
                        vec_text(members[inner].offset),
                        members[inner].diameter
                    ),
                    format!(
                        "a member not inside another: it lies within member {outer} (centre \
                         distance {d:.6e} m + its radius <= radius {:.6e} m); remove it",
                        ra.max(rb)
                    ),
                ));
            }
            if d <= (ra + rb) * (1.0 + TOUCH_TOLERANCE) {
                let (x, y) = (root(&mut parent, i), root(&mut parent, j));
                parent[x] = y;
            }
        }
    }
    let r0 = root(&mut parent, 0);
    if let Some(i) = (1..n).find(|&i| root(&mut parent, i) != r0) {
        return Err(c.fail(
            &format!("{key}.members.{i}"),
            format!(
                "offset {} diameter {}",
                vec_text(members[i].offset),
                members[i].diameter
            ),
            "a member that touches or overlaps the others: the members must form one connected \
             body (centre distance <= sum of radii along a chain from member 0)",
        ));
    }
    Ok(())
}

#[cfg(test)]
impl ClumpSpec {
    /// One clump named "t" of material "m" with these members (offset from the reference
    /// point, diameter; m), everything else at its default: the unit tests' clump.
    pub fn of_members(members: &[(Vec3, f64)]) -> ClumpSpec {
        ClumpSpec {
            name: "t".into(),
            material: "m".into(),
            members: members
                .iter()
                .map(|(o, d)| MemberSpec {
                    offset: *o,
                    diameter: *d,
                })
                .collect(),
            count: 1,
            region: None,
            seed: 1,
            velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
            orientation: Default::default(),
        }
    }
}
