//! The simulated MAM dish (seed 001 Fig. 4–5): grooves from a layout, one specimen per well,
//! impurities, all in dish µm and reproducible from a seed.

use super::impurity::{self, Impurity};
use super::specimen::{self, Specimen};
use super::stage::EmbryoMix;
use crate::layout::{Groove, MamLayout, SampleKind};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How a scene is populated: empty grooves, the embryos' stages (and dead ones), and the
/// impurities that seed 001's recognition must reject (Fig. 1a-iv, v).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneOptions {
    /// Fraction of zone wells left empty (0 = every groove holds a specimen).
    pub empty_fraction: f64,
    /// Shares of the embryo looks in the embryo wells ([`EmbryoMix::default`]: the module table
    /// of [`super::stage`]).
    pub embryo_mix: EmbryoMix,
    /// Dust specks per mm² of dish.
    pub dust_per_mm2: f64,
    /// Fibres per mm² of dish.
    pub fibres_per_mm2: f64,
    /// Air bubbles per mm² of dish.
    pub bubbles_per_mm2: f64,
    /// Probability that a specimen's groove holds an extra speck or fibre next to it.
    pub impurity_near_specimen: f64,
    /// Agarose beyond the outer wells, in µm, that also gets impurities.
    pub margin_um: f64,
}

impl Default for SceneOptions {
    fn default() -> Self {
        Self {
            empty_fraction: 0.0,
            embryo_mix: EmbryoMix::default(),
            dust_per_mm2: 0.5,
            fibres_per_mm2: 0.02,
            bubbles_per_mm2: 0.015,
            impurity_near_specimen: 0.3,
            margin_um: 3000.0,
        }
    }
}

/// One groove of the MAM in dish µm (seed 001 Fig. 4a), with or without a specimen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GrooveSite {
    /// The well (m, n), 1-based as in seed 001 Fig. 5.
    pub well: (u32, u32),
    /// What the well's zone holds.
    pub kind: SampleKind,
    /// Groove centre in dish µm.
    pub center_um: [f64; 2],
    /// Groove footprint.
    pub groove: Groove,
}

impl GrooveSite {
    /// Bounding box `[x_min, y_min, x_max, y_max]` in dish µm.
    pub fn bbox_um(&self) -> [f64; 4] {
        let [x, y] = self.center_um;
        let (hw, hl) = (self.groove.width_um / 2.0, self.groove.length_um / 2.0);
        [x - hw, y - hl, x + hw, y + hl]
    }
}

/// A populated MAM dish: what the simulated microscope camera looks at (seed 001 Fig. 4b, 7).
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Every groove of every zone.
    pub grooves: Vec<GrooveSite>,
    /// One specimen per occupied groove.
    pub specimens: Vec<Specimen>,
    /// Dust, fibres and bubbles.
    pub impurities: Vec<Impurity>,
}

impl Scene {
    /// Populate `layout` reproducibly from `seed`: the specimen of well (m, n) depends only on
    /// the seed and (m, n), so changing impurity densities keeps the same specimens.
    pub fn generate(layout: &MamLayout, seed: u64, options: &SceneOptions) -> Self {
        let mut grooves = Vec::new();
        let mut specimens = Vec::new();
        let mut impurities = Vec::new();
        for well in layout.wells() {
            grooves.push(GrooveSite {
                well: (well.m, well.n),
                kind: well.kind,
                center_um: well.center_um,
                groove: well.groove,
            });
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(u64::from(well.m) << 32 | u64::from(well.n));
            if rng.random::<f64>() < options.empty_fraction {
                continue;
            }
            let s = specimen::generate(&well, &options.embryo_mix, &mut rng);
            if rng.random::<f64>() < options.impurity_near_specimen {
                let [x0, y0, x1, y1] = s.bbox_um();
                let g = well.groove;
                let near = [
                    rng.random_range(x0..=x1).clamp(
                        well.center_um[0] - g.width_um / 2.0,
                        well.center_um[0] + g.width_um / 2.0,
                    ),
                    rng.random_range(y0..=y1),
                ];
                impurities.push(if rng.random_bool(0.7) {
                    impurity::dust(near, &mut rng)
                } else {
                    impurity::fibre(near, &mut rng)
                });
            }
            specimens.push(s);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let m = options.margin_um;
        let lo = [-layout.pitch_x_um / 2.0 - m, -layout.pitch_y_um / 2.0 - m];
        let hi = [
            (f64::from(layout.columns) - 0.5) * layout.pitch_x_um + m,
            (f64::from(layout.rows) - 0.5) * layout.pitch_y_um + m,
        ];
        let area_mm2 = (hi[0] - lo[0]) * (hi[1] - lo[1]) / 1e6;
        let mut scatter = |density: f64, make: fn([f64; 2], &mut ChaCha8Rng) -> Impurity| {
            for _ in 0..(density * area_mm2).round() as usize {
                let p = [
                    rng.random_range(lo[0]..hi[0]),
                    rng.random_range(lo[1]..hi[1]),
                ];
                impurities.push(make(p, &mut rng));
            }
        };
        scatter(options.dust_per_mm2, impurity::dust);
        scatter(options.fibres_per_mm2, impurity::fibre);
        scatter(options.bubbles_per_mm2, impurity::bubble);
        Self {
            grooves,
            specimens,
            impurities,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::specimen::Body;

    fn seed_layout() -> MamLayout {
        MamLayout::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/layouts/mam-seed001.toml"
        ))
        .expect("seed layout loads")
    }

    #[test]
    fn generation_is_deterministic_per_seed() {
        let layout = seed_layout();
        let opts = SceneOptions::default();
        let a = Scene::generate(&layout, 7, &opts);
        assert_eq!(a, Scene::generate(&layout, 7, &opts));
        assert_ne!(a, Scene::generate(&layout, 8, &opts));
        assert_eq!(a.specimens.len(), 88);
        assert_eq!(a.grooves.len(), 88);
        assert!(
            a.impurities.len() > 100,
            "{} impurities",
            a.impurities.len()
        );
    }

    #[test]
    fn specimens_fit_their_grooves_and_orientation() {
        let layout = seed_layout();
        let scene = Scene::generate(&layout, 3, &SceneOptions::default());
        for (s, g) in scene.specimens.iter().zip(&scene.grooves) {
            assert_eq!(s.well, g.well);
            let [x0, y0, x1, y1] = g.bbox_um();
            let [cx, cy] = s.center_um();
            assert!(
                (x0..=x1).contains(&cx) && (y0..=y1).contains(&cy),
                "{:?}",
                s.well
            );
            match (&s.body, s.kind) {
                (Body::Embryo(e), SampleKind::Embryo) => {
                    let c = &e.chorion;
                    let d = (e.yolk_center_um[0] - c.center_um[0])
                        .hypot(e.yolk_center_um[1] - c.center_um[1]);
                    assert!(d + e.yolk_radius_um < c.semi_axes_um[1] - c.thickness_um);
                    let r = c.mean_radius_um();
                    assert!(
                        (550.0..600.0).contains(&r),
                        "chorion {:.0} µm across",
                        2.0 * r
                    );
                    let [gx0, gy0, gx1, gy1] = s.bbox_um();
                    assert!(
                        x0 <= gx0 && gx1 <= x1 && y0 <= gy0 && gy1 <= y1,
                        "{:?}",
                        s.well
                    );
                }
                (Body::Larva(l), SampleKind::LarvaHeadUp) => {
                    assert!(l.snout_um[1] < cy && cy < g.center_um[1]);
                }
                (Body::Larva(l), SampleKind::LarvaHeadDown) => {
                    assert!(l.snout_um[1] > cy && cy > g.center_um[1]);
                }
                other => panic!("body does not match kind: {other:?}"),
            }
        }
    }

    #[test]
    fn a_dish_with_some_dead_embryos_holds_every_look_and_the_dead_have_no_target() {
        use crate::sim::stage::{EmbryoMix, Look};
        let layout = seed_layout();
        let options = SceneOptions {
            embryo_mix: EmbryoMix {
                dead: 0.05,
                ..EmbryoMix::default()
            },
            ..SceneOptions::default()
        };
        let mut looks = std::collections::BTreeMap::new();
        for seed in 0..4 {
            for s in Scene::generate(&layout, seed, &options).specimens {
                assert_eq!(s.target_um().is_none(), s.look() == Look::Dead);
                *looks.entry(s.look()).or_insert(0) += 1;
            }
        }
        for look in [
            Look::CellMass,
            Look::Epiboly,
            Look::Curled,
            Look::Dead,
            Look::Larva,
        ] {
            assert!(looks.get(&look).copied().unwrap_or(0) > 0, "{looks:?}");
        }
        let default = Scene::generate(&layout, 0, &SceneOptions::default());
        assert!(default.specimens.iter().all(|s| s.look() != Look::Dead));
    }

    #[test]
    fn empty_fraction_leaves_wells_empty_but_keeps_others() {
        let layout = seed_layout();
        let full = Scene::generate(&layout, 11, &SceneOptions::default());
        let opts = SceneOptions {
            empty_fraction: 0.5,
            ..SceneOptions::default()
        };
        let half = Scene::generate(&layout, 11, &opts);
        assert!(
            (20..70).contains(&half.specimens.len()),
            "{}",
            half.specimens.len()
        );
        for s in &half.specimens {
            let same = full.specimens.iter().find(|f| f.well == s.well);
            assert_eq!(same, Some(s));
        }
    }
}
