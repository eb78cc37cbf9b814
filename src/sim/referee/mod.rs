//! The final judgement of a simulated run (DESIGN.md "Invariants": only tests and the final
//! judgement may read the simulator's truth). After a run, the referee looks at every
//! injection the simulated Nanoject III delivered and says, from the scene's true yolks, which
//! groove it went into and whether the needle tip was inside that yolk (seed 001 eq. 12's
//! "successful injection"). An injection into a dead (coagulated) embryo is a failure: it has no
//! yolk, and the groove should have been skipped like one without a target. Nothing that runs
//! the rig sees it.

pub mod imd;

use crate::layout::MamLayout;
use crate::sim::Scene;
use crate::sim::devices::world::SimWorld;
use std::collections::{HashMap, HashSet};
use std::sync::Arc;

/// How far below the agarose surface a tip may end and still count (it went through the yolk
/// resting on the surface and stopped in the gel just beneath).
pub const MAX_BELOW_SURFACE_UM: f64 = 30.0;

/// One injection as the referee scores it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Verdict {
    /// The groove (m, n) under the needle tip, if any.
    pub well: Option<(u32, u32)>,
    /// The tip was inside the true yolk of that groove's specimen: within its radius of the
    /// yolk centre across, and between [`MAX_BELOW_SURFACE_UM`] below the agarose surface and
    /// one yolk radius above it (the yolk rests on the surface).
    pub hit: bool,
    /// Distance from the tip to the true yolk centre in µm (∞ without a yolk).
    pub miss_um: f64,
    /// The groove held a dead embryo: the injection is a failure whatever it touched.
    pub dead: bool,
}

/// The referee of one simulated dish.
pub struct Referee {
    world: Arc<SimWorld>,
    layout: MamLayout,
    yolks_um: HashMap<(u32, u32), ([f64; 2], f64)>,
    dead: HashSet<(u32, u32)>,
}

impl Referee {
    /// A referee over `world` with the specimens of `scene` in `layout`'s grooves.
    pub fn new(world: Arc<SimWorld>, layout: &MamLayout, scene: &Scene) -> Self {
        let yolks_um = scene
            .specimens
            .iter()
            .filter_map(|s| Some((s.well, s.yolk_um()?)))
            .collect();
        let dead = scene
            .specimens
            .iter()
            .filter(|s| s.yolk_um().is_none())
            .map(|s| s.well)
            .collect();
        Self {
            world,
            layout: layout.clone(),
            yolks_um,
            dead,
        }
    }

    /// Score a needle tip `tip_rel_axis_um` with the stage at `stage_um`.
    pub fn score(&self, stage_um: [f64; 2], tip_rel_axis_um: [f64; 3]) -> Verdict {
        let origin = self.world.config().dish_origin_um;
        let dish = [
            stage_um[0] - origin[0] + tip_rel_axis_um[0],
            stage_um[1] - origin[1] + tip_rel_axis_um[1],
        ];
        let well = self.layout.well_under_axis(dish);
        let (hit, miss_um) = match well.and_then(|w| self.yolks_um.get(&w)) {
            Some((c, r)) => {
                let d = (dish[0] - c[0]).hypot(dish[1] - c[1]);
                let z = tip_rel_axis_um[2];
                (d <= *r && (-MAX_BELOW_SURFACE_UM..=*r).contains(&z), d)
            }
            None => (false, f64::INFINITY),
        };
        let dead = well.is_some_and(|w| self.dead.contains(&w));
        Verdict {
            well,
            hit,
            miss_um,
            dead,
        }
    }

    /// The grooves holding a dead embryo: a run must skip them (for a benchmark's report).
    pub fn dead_wells(&self) -> Vec<(u32, u32)> {
        let mut wells: Vec<_> = self.dead.iter().copied().collect();
        wells.sort_unstable();
        wells
    }

    /// Every injection delivered so far, scored.
    pub fn injections(&self) -> Vec<Verdict> {
        self.world
            .injections()
            .iter()
            .map(|r| self.score(r.stage_um, r.needle_tip_rel_axis_um))
            .collect()
    }

    /// Rig time since start, s (for the bench's report).
    pub fn rig_time_s(&self) -> f64 {
        self.world.clock().now().as_secs_f64()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::VirtualClock;
    use crate::sim::devices::SimRigConfig;
    use crate::sim::{EmbryoMix, Look, SceneOptions};

    fn referee(mix: EmbryoMix) -> (Referee, MamLayout, Scene) {
        let layout = MamLayout::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/layouts/plate-4x6.toml"
        ))
        .expect("plate layout loads");
        let options = SceneOptions {
            embryo_mix: mix,
            ..SceneOptions::default()
        };
        let scene = Scene::generate(&layout, 4, &options);
        let world = SimWorld::new(Arc::new(VirtualClock::default()), SimRigConfig::default());
        (Referee::new(world, &layout, &scene), layout, scene)
    }

    #[test]
    fn a_needle_in_the_yolk_hits_and_one_in_a_dead_embryo_fails() {
        let origin = SimRigConfig::default().dish_origin_um;
        let stage_over = |c: [f64; 2]| [origin[0] + c[0], origin[1] + c[1]];
        let (live, _, scene) = referee(EmbryoMix::only(Look::CellMass));
        let s = &scene.specimens[0];
        let target = s.target_um().expect("a live embryo has a target");
        let v = live.score(stage_over(target), [0.0, 0.0, 10.0]);
        assert_eq!(
            (v.well, v.hit, v.dead),
            (Some(s.well), true, false),
            "{v:?}"
        );
        assert!(v.miss_um < 1e-6);
        assert!(live.dead_wells().is_empty());

        let (dead, layout, scene) = referee(EmbryoMix::only(Look::Dead));
        assert_eq!(dead.dead_wells().len(), 24);
        let s = &scene.specimens[0];
        assert_eq!(s.target_um(), None);
        for at in [s.center_um(), layout.well_center_um(s.well.0, s.well.1)] {
            let v = dead.score(stage_over(at), [0.0, 0.0, 10.0]);
            assert_eq!(
                (v.well, v.hit, v.dead),
                (Some(s.well), false, true),
                "{v:?}"
            );
            assert!(v.miss_um.is_infinite());
        }
    }
}
