//! The final judgement of a simulated run (DESIGN.md "Invariants": only tests and the final
//! judgement may read the simulator's truth). After a run, the referee looks at every
//! injection the simulated Nanoject III delivered and says, from the scene's true yolks, which
//! groove it went into and whether the needle tip was inside that yolk (seed 001 eq. 12's
//! "successful injection"). Nothing that runs the rig sees it.

use crate::layout::MamLayout;
use crate::sim::Scene;
use crate::sim::devices::world::SimWorld;
use std::collections::HashMap;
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
    /// Distance from the tip to the true yolk centre in µm (∞ without a specimen).
    pub miss_um: f64,
}

/// The referee of one simulated dish.
pub struct Referee {
    world: Arc<SimWorld>,
    layout: MamLayout,
    yolks_um: HashMap<(u32, u32), ([f64; 2], f64)>,
}

impl Referee {
    /// A referee over `world` with the specimens of `scene` in `layout`'s grooves.
    pub fn new(world: Arc<SimWorld>, layout: &MamLayout, scene: &Scene) -> Self {
        let yolks_um = scene
            .specimens
            .iter()
            .map(|s| (s.well, (s.yolk_center_um(), s.yolk_radius_um())))
            .collect();
        Self {
            world,
            layout: layout.clone(),
            yolks_um,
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
        Verdict { well, hit, miss_um }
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
