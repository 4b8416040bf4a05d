//! The sizes of a particle group: a fixed diameter or draws from its distribution (uniform,
//! truncated normal by rejection, discrete with weights).

use crate::particles::insert::messages::out_of_range;
use crate::particles::insert::rng::Rng;
use crate::scene::validate::number;
use crate::scene::{
    Diameter, DiameterDistribution, DiameterDistributionKind, ParticleGroup, Scene, SceneError,
};

/// The group's `count` diameters, m: fixed or drawn from its distribution.
pub fn draw_diameters(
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
