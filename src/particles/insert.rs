//! Particle insertion: the initial particles of a scene's `[[particles]]` groups, by
//! random non-overlapping placement, a lattice, or a file; sizes from a fixed diameter or a
//! seeded size distribution.
//!
//! Groups are inserted in order and never overlap each other. Overlap queries go through a
//! uniform grid hash whose cell is the largest diameter, so each query looks at 27 cells.

use super::InitialParticles;
use crate::scene::validate::{number, vector, AXES};
use crate::scene::{
    Diameter, DiameterDistribution, DiameterDistributionKind, ParticleGroup, Placement, Region,
    Scene, SceneError,
};
use crate::vec3::{self, Vec3};
use rng::Rng;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Highest solid fraction random placement is asked for. Random sequential addition of
/// equal spheres jams near 0.38 (Feder 1980, J. Theor. Biol. 87, 237; Torquato, *Random
/// Heterogeneous Materials*, 2002, sec. 3.4); above 0.35 it slows to a crawl before that.
pub const RANDOM_FILL_LIMIT: f64 = 0.35;

/// Random placement gives up after this many attempts per requested particle.
pub const ATTEMPTS_PER_PARTICLE: usize = 1000;

/// Lattice spacing over the largest diameter: a small gap, so that lattice neighbours do
/// not start in contact.
pub const LATTICE_GAP_FACTOR: f64 = 1.0001;

/// Overlap of file-given particles tolerated, as a fraction of the sum of the radii: the
/// rounding of touching particles written with six significant digits.
pub const FILE_OVERLAP_TOLERANCE: f64 = 1e-6;

/// Inserts every group of the scene, in order. Errors name the group's keys.
pub fn insert_particles(scene: &Scene) -> Result<InitialParticles, SceneError> {
    let mut out = InitialParticles::default();
    let mut group_starts = Vec::with_capacity(scene.particles.len());
    for (index, group) in scene.particles.iter().enumerate() {
        let key = format!("particles.{index}");
        let material = material_index(scene, &key, &group.material)?;
        let start = out.len();
        group_starts.push(start);
        match &group.file {
            Some(file) => read_file(scene, &key, file, group, &group_starts, &mut out)?,
            None => {
                let mut rng = Rng::new(group.seed, index as u64);
                let diameters = draw_diameters(scene, &key, group, &mut rng)?;
                let region = group.region.unwrap_or(Region {
                    min: scene.domain.min,
                    max: scene.domain.max,
                });
                let mut packing = Packing::new(&mut out, max_of(&diameters));
                match group.placement {
                    Placement::Random => place_random(
                        scene,
                        &key,
                        group,
                        region,
                        diameters,
                        &mut rng,
                        &mut packing,
                    )?,
                    Placement::Lattice => {
                        place_lattice(scene, &key, group, region, &diameters, &mut packing)?
                    }
                }
                let n = out.len();
                out.velocity.resize(n, group.velocity);
            }
        }
        let n = out.len();
        out.angular_velocity.resize(n, group.angular_velocity);
        out.material.resize(n, material);
    }
    Ok(out)
}

fn out_of_range(scene: &Scene, key: String, value: String, expected: String) -> SceneError {
    SceneError::OutOfRange {
        file: scene.source.clone(),
        key,
        value,
        expected,
    }
}

/// Index of a material in the scene's (alphabetical) `materials` order.
fn material_index(scene: &Scene, key: &str, name: &str) -> Result<u16, SceneError> {
    let names: Vec<&str> = scene.materials.keys().map(String::as_str).collect();
    let bad = |expected: String| {
        out_of_range(
            scene,
            format!("{key}.material"),
            format!("{name:?}"),
            expected,
        )
    };
    let index = names.iter().position(|n| *n == name).ok_or_else(|| {
        bad(format!(
            "no material of that name; valid names: {}",
            names.join(", ")
        ))
    })?;
    u16::try_from(index).map_err(|_| {
        bad(format!(
            "at most {} materials are supported",
            u16::MAX as usize + 1
        ))
    })
}

/// A computed quantity in a message (four significant digits).
fn computed(v: f64) -> String {
    format!("{v:.3e}")
}

fn max_of(values: &[f64]) -> f64 {
    values.iter().copied().fold(0.0, f64::max)
}

fn sphere_volume(diameter: f64) -> f64 {
    PI / 6.0 * diameter.powi(3)
}

// ---------------------------------------------------------------------------------------
// Sizes

/// The group's `count` diameters, m: fixed or drawn from its distribution.
fn draw_diameters(
    scene: &Scene,
    key: &str,
    group: &ParticleGroup,
    rng: &mut Rng,
) -> Result<Vec<f64>, SceneError> {
    match &group.diameter {
        Some(Diameter::Fixed(d)) => Ok(vec![*d; group.count]),
        Some(Diameter::Distribution(dist)) => (0..group.count)
            .map(|_| {
                draw_diameter(dist, rng).ok_or_else(|| {
                    out_of_range(
                        scene,
                        format!("{key}.diameter"),
                        format!("mean {}, std {}", number(dist.mean.unwrap_or(0.0)), number(dist.std.unwrap_or(0.0))),
                        format!(
                            "the truncation to [{}, {}] holds too little of the normal distribution \
                             ({NORMAL_TRIES} draws in a row fell outside): widen min and max or raise std",
                            number(dist.min.unwrap_or(0.0)),
                            number(dist.max.unwrap_or(f64::INFINITY))
                        ),
                    )
                })
            })
            .collect(),
        None => Err(out_of_range(
            scene,
            format!("{key}.diameter"),
            "(missing)".into(),
            "a particle group needs either `diameter` or `file`".into(),
        )),
    }
}

/// Draws of a truncated normal before giving up on one diameter.
const NORMAL_TRIES: usize = 10_000;

/// One diameter from a validated distribution; `None` when the truncated normal's
/// rejection sampling fails `NORMAL_TRIES` times in a row.
fn draw_diameter(d: &DiameterDistribution, rng: &mut Rng) -> Option<f64> {
    match d.distribution {
        DiameterDistributionKind::Uniform => {
            let (min, max) = (d.min?, d.max?);
            Some(min + (max - min) * rng.uniform())
        }
        DiameterDistributionKind::Normal => {
            let (mean, std) = (d.mean?, d.std.unwrap_or(0.0));
            if std == 0.0 {
                return Some(mean);
            }
            let (low, high) = (d.min.unwrap_or(0.0), d.max.unwrap_or(f64::INFINITY));
            // Without a lower bound, diameters must still be positive.
            let inside = |x: f64| x >= low && x <= high && x > 0.0;
            (0..NORMAL_TRIES)
                .map(|_| mean + std * rng.standard_normal())
                .find(|&x| inside(x))
        }
        DiameterDistributionKind::Discrete => {
            let total: f64 = d.weights.iter().sum();
            let target = rng.uniform() * total;
            let mut cumulative = 0.0;
            for (&value, &weight) in d.values.iter().zip(&d.weights) {
                cumulative += weight;
                if target < cumulative {
                    return Some(value);
                }
            }
            // Rounding at the top end: the last value with a positive weight.
            d.values
                .iter()
                .zip(&d.weights)
                .rev()
                .find(|(_, w)| **w > 0.0)
                .map(|(v, _)| *v)
        }
    }
}

// ---------------------------------------------------------------------------------------
// Overlap queries

/// Uniform grid hash over sphere centres. Valid while `cell` is at least the largest
/// diameter stored or queried: then overlapping spheres sit in neighbouring cells.
struct Grid {
    inverse_cell: f64,
    cells: HashMap<[i64; 3], Vec<u32>>,
}

impl Grid {
    fn new(cell: f64) -> Self {
        Grid {
            inverse_cell: 1.0 / cell,
            cells: HashMap::new(),
        }
    }

    fn cell_of(&self, p: Vec3) -> [i64; 3] {
        p.map(|x| (x * self.inverse_cell).floor() as i64)
    }

    fn insert(&mut self, p: Vec3, index: usize) {
        let index = u32::try_from(index).expect("fewer than 2^32 particles");
        self.cells.entry(self.cell_of(p)).or_default().push(index);
    }

    /// The first stored sphere that overlaps the sphere (`p`, `r`) by more than
    /// `tolerance` times the sum of the radii: its index and the overlap, m.
    fn first_overlap(
        &self,
        p: Vec3,
        r: f64,
        tolerance: f64,
        position: &[Vec3],
        radius: &[f64],
    ) -> Option<(usize, f64)> {
        let [cx, cy, cz] = self.cell_of(p);
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let Some(members) = self.cells.get(&[cx + dx, cy + dy, cz + dz]) else {
                        continue;
                    };
                    for &j in members {
                        let j = j as usize;
                        let reach = r + radius[j];
                        let overlap = reach - vec3::norm(vec3::sub(p, position[j]));
                        if overlap > tolerance * reach {
                            return Some((j, overlap));
                        }
                    }
                }
            }
        }
        None
    }
}

/// The particles inserted so far with a grid over them, sized for a new group.
struct Packing<'a> {
    out: &'a mut InitialParticles,
    grid: Grid,
}

impl<'a> Packing<'a> {
    /// A grid over `out` good for new spheres up to `largest_new` in diameter.
    fn new(out: &'a mut InitialParticles, largest_new: f64) -> Self {
        let cell = (2.0 * max_of(&out.radius)).max(largest_new);
        let mut grid = Grid::new(if cell > 0.0 { cell } else { 1.0 });
        for (i, &p) in out.position.iter().enumerate() {
            grid.insert(p, i);
        }
        Packing { out, grid }
    }

    fn overlap(&self, p: Vec3, r: f64, tolerance: f64) -> Option<(usize, f64)> {
        self.grid
            .first_overlap(p, r, tolerance, &self.out.position, &self.out.radius)
    }

    fn push(&mut self, p: Vec3, r: f64) {
        self.grid.insert(p, self.out.len());
        self.out.position.push(p);
        self.out.radius.push(r);
    }
}

// ---------------------------------------------------------------------------------------
// Placement

fn extent(region: &Region) -> Vec3 {
    vec3::sub(region.max, region.min)
}

/// Refuses a region narrower than the largest diameter on some axis.
fn check_fits(
    scene: &Scene,
    key: &str,
    group: &ParticleGroup,
    region: &Region,
    largest: f64,
) -> Result<(), SceneError> {
    let size = extent(region);
    match (0..3).find(|&a| size[a] < largest) {
        None => Ok(()),
        Some(a) => Err(out_of_range(
            scene,
            format!("{key}.region"),
            region_text(group, region),
            format!(
                "the region is {} m wide on {}, narrower than the largest diameter {} m; enlarge the region",
                number(size[a]),
                AXES[a],
                number(largest)
            ),
        )),
    }
}

fn region_text(group: &ParticleGroup, region: &Region) -> String {
    let whole = if group.region.is_none() {
        " (the whole domain)"
    } else {
        ""
    };
    format!("{} .. {}{whole}", vector(region.min), vector(region.max))
}

/// Random sequential addition, largest spheres first, each fully inside the region and
/// clear of every sphere placed before.
fn place_random(
    scene: &Scene,
    key: &str,
    group: &ParticleGroup,
    region: Region,
    mut diameters: Vec<f64>,
    rng: &mut Rng,
    packing: &mut Packing,
) -> Result<(), SceneError> {
    diameters.sort_by(|a, b| b.total_cmp(a));
    check_fits(scene, key, group, &region, max_of(&diameters))?;
    let size = extent(&region);
    let region_volume = size[0] * size[1] * size[2];
    let solid: f64 = diameters.iter().map(|&d| sphere_volume(d)).sum();
    let fraction = solid / region_volume;
    if fraction > RANDOM_FILL_LIMIT {
        return Err(out_of_range(
            scene,
            format!("{key}.count"),
            group.count.to_string(),
            format!(
                "the region is too small for random placement: {} particles take {} m^3 of solid in \
                 {} m^3 ({}), a solid fraction of {fraction:.3}, above the limit {RANDOM_FILL_LIMIT} \
                 (random sequential addition jams near 0.38: Feder 1980, Torquato 2002); lower {key}.count \
                 to at most {}, enlarge {key}.region, or use placement = \"lattice\"",
                group.count,
                computed(solid),
                computed(region_volume),
                region_text(group, &region),
                (group.count as f64 * RANDOM_FILL_LIMIT / fraction).floor() as usize,
            ),
        ));
    }
    let budget = ATTEMPTS_PER_PARTICLE.saturating_mul(diameters.len());
    let mut attempts = 0;
    for (placed, &d) in diameters.iter().enumerate() {
        let r = 0.5 * d;
        loop {
            if attempts == budget {
                return Err(out_of_range(
                    scene,
                    format!("{key}.count"),
                    group.count.to_string(),
                    format!(
                        "random placement found room for only {placed} of {} particles in {} after {budget} \
                         attempts (other groups' particles take room too); lower {key}.count, enlarge \
                         {key}.region, or use placement = \"lattice\"",
                        group.count,
                        region_text(group, &region)
                    ),
                ));
            }
            attempts += 1;
            let p: Vec3 =
                std::array::from_fn(|a| region.min[a] + r + (size[a] - d) * rng.uniform());
            if packing.overlap(p, r, 0.0).is_none() {
                packing.push(p, r);
                break;
            }
        }
    }
    Ok(())
}

/// A simple cubic lattice at spacing `LATTICE_GAP_FACTOR` times the largest diameter,
/// x fastest, then y, then z, from the region's min corner; sites taken by earlier groups
/// are skipped.
fn place_lattice(
    scene: &Scene,
    key: &str,
    group: &ParticleGroup,
    region: Region,
    diameters: &[f64],
    packing: &mut Packing,
) -> Result<(), SceneError> {
    let largest = max_of(diameters);
    check_fits(scene, key, group, &region, largest)?;
    let r_max = 0.5 * largest;
    let spacing = largest * LATTICE_GAP_FACTOR;
    let size = extent(&region);
    // Site k's sphere ends at min + 2 r_max + k spacing, which must not pass max.
    let sites: [u64; 3] =
        std::array::from_fn(|a| ((size[a] - largest) / spacing).floor() as u64 + 1);
    let total = sites.iter().fold(1u64, |acc, &n| acc.saturating_mul(n));
    let mut next = 0;
    let mut blocked = 0u64;
    'sites: for k in 0..sites[2] {
        for j in 0..sites[1] {
            for i in 0..sites[0] {
                if next == diameters.len() {
                    break 'sites;
                }
                let p: Vec3 =
                    std::array::from_fn(|a| region.min[a] + r_max + [i, j, k][a] as f64 * spacing);
                let r = 0.5 * diameters[next];
                if packing.overlap(p, r, 0.0).is_some() {
                    blocked += 1;
                    continue;
                }
                packing.push(p, r);
                next += 1;
            }
        }
    }
    if next == diameters.len() {
        return Ok(());
    }
    let taken = if blocked > 0 {
        format!(", {blocked} of them taken by earlier groups' particles")
    } else {
        String::new()
    };
    Err(out_of_range(
        scene,
        format!("{key}.count"),
        group.count.to_string(),
        format!(
            "the region {} holds only {total} lattice sites ({} x {} x {} at spacing {} m){taken}; \
             lower {key}.count to at most {}, or enlarge {key}.region",
            region_text(group, &region),
            sites[0],
            sites[1],
            sites[2],
            number(spacing),
            total - blocked
        ),
    ))
}

// ---------------------------------------------------------------------------------------
// Particle files

/// The columns of a particle file, by position in a row.
struct Columns {
    count: usize,
    position: [usize; 3],
    diameter: usize,
    velocity: Option<[usize; 3]>,
}

const COLUMN_NAMES: [&str; 7] = ["x", "y", "z", "diameter", "vx", "vy", "vz"];

impl Columns {
    fn parse(header: &str) -> Result<Columns, String> {
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        let mut at = [None; 7];
        for (i, name) in names.iter().enumerate() {
            let Some(c) = COLUMN_NAMES.iter().position(|n| n == name) else {
                let mut m = if name.parse::<f64>().is_ok() {
                    format!("`{name}` is a number, but the first line must be a header naming the columns")
                } else {
                    format!("unknown column `{name}`")
                };
                m.push_str(&format!("; valid columns: {}", COLUMN_NAMES.join(", ")));
                if let Some(c) = crate::scene::names::closest(name, &COLUMN_NAMES) {
                    m.push_str(&format!(" (did you mean `{c}`?)"));
                }
                m.push_str("; e.g. the header `x,y,z,diameter`");
                return Err(m);
            };
            if at[c].replace(i).is_some() {
                return Err(format!("column `{name}` is given twice"));
            }
        }
        let required = |c: usize| {
            at[c].ok_or_else(|| {
                format!(
                    "the header has no column `{}`; x, y, z and diameter are required",
                    COLUMN_NAMES[c]
                )
            })
        };
        let velocity = match (at[4], at[5], at[6]) {
            (Some(vx), Some(vy), Some(vz)) => Some([vx, vy, vz]),
            (None, None, None) => None,
            _ => return Err("give all three of vx, vy, vz, or none".into()),
        };
        Ok(Columns {
            count: names.len(),
            position: [required(0)?, required(1)?, required(2)?],
            diameter: required(3)?,
            velocity,
        })
    }
}

/// One particle of a file, with its line number.
struct Row {
    line: usize,
    position: Vec3,
    diameter: f64,
    velocity: Option<Vec3>,
}

fn parse_row(columns: &Columns, text: &str) -> Result<Row, String> {
    let fields: Vec<&str> = text.split(',').map(str::trim).collect();
    if fields.len() != columns.count {
        return Err(format!(
            "expected {} comma-separated values as in the header, found {}",
            columns.count,
            fields.len()
        ));
    }
    let value = |i: usize| -> Result<f64, String> {
        match fields[i].parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(format!(
                "`{}` in column {} is not a finite number",
                fields[i],
                i + 1
            )),
        }
    };
    let vector =
        |c: [usize; 3]| -> Result<Vec3, String> { Ok([value(c[0])?, value(c[1])?, value(c[2])?]) };
    Ok(Row {
        line: 0,
        position: vector(columns.position)?,
        diameter: value(columns.diameter)?,
        velocity: columns.velocity.map(vector).transpose()?,
    })
}

/// Reads a group's particle file: a CSV with a header, relative to the scene file.
fn read_file(
    scene: &Scene,
    key: &str,
    file: &Path,
    group: &ParticleGroup,
    group_starts: &[usize],
    out: &mut InitialParticles,
) -> Result<(), SceneError> {
    let path: PathBuf = scene.base_dir().join(file);
    let fail = |line: Option<usize>, message: String| SceneError::ReferencedFile {
        file: scene.source.clone(),
        key: format!("{key}.file"),
        referenced: path.clone(),
        message: match line {
            Some(line) => format!("line {line}: {message}"),
            None => message,
        },
    };
    let text =
        std::fs::read_to_string(&path).map_err(|e| fail(None, format!("cannot read it: {e}")))?;
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (header_line, header) = lines.next().ok_or_else(|| {
        fail(
            None,
            "the file is empty; it needs a header line naming the columns (x,y,z,diameter and optionally vx,vy,vz) \
             and one line per particle"
                .into(),
        )
    })?;
    let columns = Columns::parse(header).map_err(|m| fail(Some(header_line), m))?;

    let domain = &scene.domain;
    let mut rows = Vec::new();
    for (line, text) in lines {
        let mut row = parse_row(&columns, text).map_err(|m| fail(Some(line), m))?;
        row.line = line;
        if row.diameter <= 0.0 {
            return Err(fail(
                Some(line),
                format!("diameter {} must be > 0", number(row.diameter)),
            ));
        }
        let r = 0.5 * row.diameter;
        if let Some(a) = (0..3)
            .find(|&a| row.position[a] - r < domain.min[a] || row.position[a] + r > domain.max[a])
        {
            return Err(fail(
                Some(line),
                format!(
                    "the particle at {} with diameter {} is not inside the domain {} .. {} on {}: \
                     the whole sphere must lie inside",
                    vector(row.position),
                    number(row.diameter),
                    vector(domain.min),
                    vector(domain.max),
                    AXES[a]
                ),
            ));
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(fail(
            None,
            "the file has a header but no particle rows".into(),
        ));
    }

    let start = out.len();
    let largest = rows.iter().map(|r| r.diameter).fold(0.0, f64::max);
    let mut packing = Packing::new(out, largest);
    for row in &rows {
        let r = 0.5 * row.diameter;
        if let Some((j, overlap)) = packing.overlap(row.position, r, FILE_OVERLAP_TOLERANCE) {
            let other = if j >= start {
                format!("the particle on line {}", rows[j - start].line)
            } else {
                let g = group_starts.partition_point(|&s| s <= j) - 1;
                format!("particle {} of particles.{g}", j - group_starts[g])
            };
            let distance = vec3::norm(vec3::sub(row.position, packing.out.position[j]));
            return Err(fail(
                Some(row.line),
                format!(
                    "the particle at {} overlaps {other} by {} m (centres {} m apart, radii sum {} m); \
                     particles must not overlap at the start",
                    vector(row.position),
                    computed(overlap),
                    computed(distance),
                    computed(r + packing.out.radius[j])
                ),
            ));
        }
        packing.push(row.position, r);
    }
    out.velocity.extend(
        rows.iter()
            .map(|row| row.velocity.unwrap_or(group.velocity)),
    );
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Random numbers

/// A small seeded generator, so that insertion is reproducible without a dependency.
pub(crate) mod rng {
    /// splitmix64 (Steele, Lea & Flood 2014): seeds the main generator.
    fn splitmix64(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// xoshiro256** (Blackman & Vigna 2018, "Scrambled linear pseudorandom number generators").
    pub struct Rng {
        s: [u64; 4],
    }

    impl Rng {
        /// A generator for `seed`; `stream` (the group index) keeps groups with the same
        /// seed from drawing the same numbers.
        pub fn new(seed: u64, stream: u64) -> Rng {
            let mut mix = stream;
            let mut state = seed ^ splitmix64(&mut mix);
            Rng {
                s: std::array::from_fn(|_| splitmix64(&mut state)),
            }
        }

        pub fn next_u64(&mut self) -> u64 {
            let s = &mut self.s;
            let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
            let t = s[1] << 17;
            s[2] ^= s[0];
            s[3] ^= s[1];
            s[1] ^= s[2];
            s[0] ^= s[3];
            s[2] ^= t;
            s[3] = s[3].rotate_left(45);
            result
        }

        /// Uniform in [0, 1), 53 random bits.
        pub fn uniform(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
        }

        /// Standard normal by the Box-Muller transform (Box & Muller 1958).
        pub fn standard_normal(&mut self) -> f64 {
            let u1 = 1.0 - self.uniform(); // in (0, 1]: the log is finite
            let u2 = self.uniform();
            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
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

    fn scene_at(dir: &Path, groups: &str) -> Scene {
        let text = format!("{BASE}{groups}");
        crate::scene::from_str(&text, &dir.join("scene.toml"), &[])
            .unwrap_or_else(|e| panic!("{e}"))
    }

    fn scene(groups: &str) -> Scene {
        scene_at(Path::new("."), groups)
    }

    fn assert_no_overlap(p: &InitialParticles) {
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

    fn assert_inside(p: &InitialParticles, region: Region) {
        for (x, r) in p.position.iter().zip(&p.radius) {
            for a in 0..3 {
                assert!(
                    x[a] - r >= region.min[a] && x[a] + r <= region.max[a],
                    "{x:?} r {r} outside"
                );
            }
        }
    }

    fn message(e: SceneError) -> String {
        e.to_string()
    }

    #[test]
    fn lattice_fills_x_first_and_counts_sites() {
        let s = scene(
            "[[particles]]\nmaterial = \"steel\"\ncount = 12\ndiameter = 0.01\nplacement = \"lattice\"\n\
             region = { min = [0.0, 0.0, 0.0], max = [0.03, 0.02, 0.1] }\n",
        );
        let p = insert_particles(&s).unwrap();
        assert_eq!(p.len(), 12);
        let spacing = 0.01 * LATTICE_GAP_FACTOR;
        assert_eq!(p.position[0], [0.005, 0.005, 0.005]);
        assert!((p.position[1][0] - (0.005 + spacing)).abs() < 1e-15);
        assert_eq!(p.position[1][1], 0.005);
        assert_no_overlap(&p);
        assert!(
            p.material.iter().all(|&m| m == 1),
            "steel is the second material"
        );

        // 0.03 m fits 2 sites on x (3 would need 0.030002 m), 0.02 m fits 1 on y, 0.1 m fits 9 on z.
        let too_many = s.particles[0].clone();
        let mut s2 = s.clone();
        s2.particles[0] = ParticleGroup {
            count: 19,
            ..too_many
        };
        let e = message(insert_particles(&s2).unwrap_err());
        assert!(e.contains("holds only 18 lattice sites (2 x 1 x 9"), "{e}");
        assert!(e.contains("particles.0.count"), "{e}");
    }

    #[test]
    fn random_placement_is_inside_and_clear() {
        let s = scene(
            "[[particles]]\nmaterial = \"glass\"\ncount = 400\ndiameter = 0.004\n\
             region = { min = [0.0, 0.0, 0.05], max = [0.1, 0.1, 0.1] }\n\
             [[particles]]\nmaterial = \"steel\"\ncount = 300\n\
             diameter = { distribution = \"uniform\", min = 0.002, max = 0.006 }\n",
        );
        let p = insert_particles(&s).unwrap();
        assert_eq!(p.len(), 700);
        assert_no_overlap(&p);
        let first = InitialParticles {
            position: p.position[..400].to_vec(),
            radius: p.radius[..400].to_vec(),
            ..Default::default()
        };
        assert_inside(&first, s.particles[0].region.unwrap());
        assert_inside(
            &p,
            Region {
                min: s.domain.min,
                max: s.domain.max,
            },
        );
        assert_eq!(p.velocity.len(), 700);
        assert_eq!(p.angular_velocity.len(), 700);
        assert_eq!(&p.material[..400], &[0; 400][..]);
        assert_eq!(&p.material[400..], &[1; 300][..]);
    }

    #[test]
    fn random_placement_is_reproducible() {
        let group = |seed: u64| {
            format!("[[particles]]\nmaterial = \"glass\"\ncount = 50\ndiameter = 0.005\nseed = {seed}\n")
        };
        let a = insert_particles(&scene(&group(7))).unwrap();
        let b = insert_particles(&scene(&group(7))).unwrap();
        let c = insert_particles(&scene(&group(8))).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.position, c.position);
    }

    #[test]
    fn too_dense_random_placement_is_refused() {
        // 0.1^3 m^3 region; 4000 spheres of 6 mm take 0.452 of it.
        let s = scene("[[particles]]\nmaterial = \"glass\"\ncount = 4000\ndiameter = 0.006\n");
        let e = message(insert_particles(&s).unwrap_err());
        assert!(
            e.contains("particles.0.count") && e.contains("= 4000"),
            "{e}"
        );
        assert!(
            e.contains("solid fraction of 0.452") && e.contains("limit 0.35"),
            "{e}"
        );
    }

    #[test]
    fn distributions_stay_within_bounds() {
        let mut rng = Rng::new(3, 0);
        let uniform = DiameterDistribution {
            distribution: DiameterDistributionKind::Uniform,
            min: Some(0.001),
            max: Some(0.003),
            mean: None,
            std: None,
            values: vec![],
            weights: vec![],
        };
        let draws: Vec<f64> = (0..20_000)
            .map(|_| draw_diameter(&uniform, &mut rng).unwrap())
            .collect();
        assert!(draws.iter().all(|&d| (0.001..=0.003).contains(&d)));
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        // Standard error of the mean: (0.002 / sqrt 12) / sqrt 20000 = 4.1e-6; allow 5 of them.
        assert!((mean - 0.002).abs() < 2e-5, "mean {mean}");

        let normal = DiameterDistribution {
            distribution: DiameterDistributionKind::Normal,
            min: Some(0.0018),
            max: Some(0.0025),
            mean: Some(0.002),
            std: Some(0.0005),
            ..uniform.clone()
        };
        let draws: Vec<f64> = (0..20_000)
            .map(|_| draw_diameter(&normal, &mut rng).unwrap())
            .collect();
        assert!(draws.iter().all(|&d| (0.0018..=0.0025).contains(&d)));

        let untruncated = DiameterDistribution {
            min: None,
            max: None,
            std: Some(0.0001),
            ..normal.clone()
        };
        let draws: Vec<f64> = (0..20_000)
            .map(|_| draw_diameter(&untruncated, &mut rng).unwrap())
            .collect();
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        let var = draws.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / draws.len() as f64;
        assert!((mean - 0.002).abs() < 5e-6, "mean {mean}");
        assert!((var.sqrt() - 0.0001).abs() < 5e-6, "std {}", var.sqrt());

        let discrete = DiameterDistribution {
            distribution: DiameterDistributionKind::Discrete,
            values: vec![0.001, 0.002, 0.004],
            weights: vec![1.0, 0.0, 3.0],
            ..uniform
        };
        let draws: Vec<f64> = (0..20_000)
            .map(|_| draw_diameter(&discrete, &mut rng).unwrap())
            .collect();
        assert!(!draws.contains(&0.002));
        let large = draws.iter().filter(|&&d| d == 0.004).count() as f64 / draws.len() as f64;
        assert!((large - 0.75).abs() < 0.02, "fraction {large}");
    }

    #[test]
    fn file_rows_become_particles() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("p.csv"),
            "# a comment\n diameter , x, y, z, vz, vy, vx\n0.01, 0.05, 0.05, 0.05, 1, 2, 3\n\n0.02,0.02,0.02,0.02,0,0,0\n",
        )
        .unwrap();
        let s = scene_at(
            dir.path(),
            "[[particles]]\nmaterial = \"glass\"\nfile = \"p.csv\"\nangular_velocity = [0.0, 0.0, 5.0]\n\
             [[particles]]\nmaterial = \"steel\"\ncount = 20\ndiameter = 0.005\nvelocity = [0.0, 0.0, -1.0]\n",
        );
        let p = insert_particles(&s).unwrap();
        assert_eq!(p.len(), 22);
        assert_eq!(p.position[0], [0.05, 0.05, 0.05]);
        assert_eq!(p.radius[..2], [0.005, 0.01]);
        assert_eq!(p.velocity[0], [3.0, 2.0, 1.0]);
        assert_eq!(p.angular_velocity[1], [0.0, 0.0, 5.0]);
        assert_eq!(p.velocity[2], [0.0, 0.0, -1.0]);
        assert_no_overlap(&p);
    }

    #[test]
    fn file_errors_name_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let s = scene_at(
            dir.path(),
            "[[particles]]\nmaterial = \"glass\"\nfile = \"p.csv\"\n",
        );
        let cases = [
            ("x,y,z\n", "line 1: the header has no column `diameter`"),
            ("x,y,z,diam\n", "line 1: unknown column `diam`"),
            ("0.1,0.1,0.1,0.01\n", "line 1: `0.1` is a number, but the first line must be a header"),
            ("x,y,z,diameter,vx\n", "give all three of vx, vy, vz"),
            ("x,y,z,diameter\n# c\n0.05,0.05,abc,0.01\n", "line 3: `abc` in column 3 is not a finite number"),
            ("x,y,z,diameter\n0.05,0.05,0.05\n", "line 2: expected 4 comma-separated values"),
            ("x,y,z,diameter\n0.05,0.05,0.05,0\n", "line 2: diameter 0 must be > 0"),
            ("x,y,z,diameter\n0.05,0.05,0.099,0.01\n", "line 2: the particle at [0.05, 0.05, 0.099]"),
            ("x,y,z,diameter\n0.05,0.05,0.05,0.01\n0.05,0.05,0.058,0.01\n", "line 3: the particle at [0.05, 0.05, 0.058] overlaps the particle on line 2 by 2.000e-3 m"),
            ("x,y,z,diameter\n", "no particle rows"),
        ];
        for (text, fragment) in cases {
            std::fs::write(dir.path().join("p.csv"), text).unwrap();
            let e = message(insert_particles(&s).unwrap_err());
            assert!(e.contains(fragment), "{text:?}: {e}");
            assert!(e.contains("particles.0.file") && e.contains("p.csv"), "{e}");
        }
        std::fs::remove_file(dir.path().join("p.csv")).unwrap();
        let e = message(insert_particles(&s).unwrap_err());
        assert!(e.contains("cannot read it"), "{e}");
    }
}
