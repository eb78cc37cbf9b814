//! The final judgement of a simulated IMD run (seed 000 IV-B): where the stage really left the
//! holder (against the coarse target, the stereoscope's axis and its focal plane), and where
//! the nano injector really put the device. Only benchmarks and tests call it, after the run.

use crate::sim::imd::ImdWorld;
use crate::sim::imd::pipette::Delivery;
use crate::sim::imd::stereoscope::{SampleHolder, StereoscopeModel, holder_edge_truth};
use std::sync::Arc;

/// Shallowest depth below the gel's surface a delivered device counts at, µm (it must be in the
/// gel, not resting on it).
pub const MIN_DEPTH_UM: f64 = 20.0;
/// Deepest, µm (deeper, the pipette pushed into the gel, not a placed device).
pub const MAX_DEPTH_UM: f64 = 200.0;
/// How far inside the gel's rim the device must be, µm.
pub const MIN_RIM_CLEARANCE_UM: f64 = 100.0;

/// Where the holder is now, as the truth has it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HolderVerdict {
    /// Distance of the holder centre from the stereoscope's axis, µm.
    pub off_axis_um: f64,
    /// Distance of the holder centre from a table point `target_mm` asked about, mm.
    pub off_target_mm: f64,
    /// Distance of the rim from the image centre, µm.
    pub rim_off_centre_um: f64,
    /// Height of the holder's top face above the focal plane, µm (signed).
    pub defocus_um: f64,
}

/// One delivery as the referee scores it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeliveryVerdict {
    /// The device left the pipette.
    pub released: bool,
    /// It went into the gel (tip over the gel and below its surface).
    pub into_gel: bool,
    /// Depth below the gel's surface, µm.
    pub depth_um: f64,
    /// Distance inside the gel's rim, µm (negative: outside the gel).
    pub rim_clearance_um: f64,
    /// Released into the gel between [`MIN_DEPTH_UM`] and [`MAX_DEPTH_UM`] deep and at least
    /// [`MIN_RIM_CLEARANCE_UM`] inside its rim.
    pub success: bool,
}

/// The referee of one simulated IMD rig.
pub struct ImdReferee {
    world: Arc<ImdWorld>,
    holder: SampleHolder,
    model: StereoscopeModel,
}

impl ImdReferee {
    /// A referee over `world`, whose holder is `holder`, seen by a stereoscope of `model`.
    pub fn new(world: Arc<ImdWorld>, holder: SampleHolder, model: StereoscopeModel) -> Self {
        Self {
            world,
            holder,
            model,
        }
    }

    /// Where the holder is now, against the table point `target_mm`.
    pub fn holder(&self, target_mm: [f64; 2]) -> HolderVerdict {
        let at = self.world.stage_origin_mm_at(self.world.clock().now());
        let rim = holder_edge_truth(&self.model, &self.holder, at.into());
        HolderVerdict {
            off_axis_um: at.x.hypot(at.y) * 1e3,
            off_target_mm: (at.x - target_mm[0]).hypot(at.y - target_mm[1]),
            rim_off_centre_um: rim.rim_distance_um.abs(),
            defocus_um: (at.z - self.world.scene().focal_plane_z_mm) * 1e3,
        }
    }

    /// Distance of the holder centre from the stereoscope's axis with the stage at `stage_um`,
    /// µm (for a position a run reported, judged after the run).
    pub fn off_axis_um_at(&self, stage_um: [f64; 3]) -> f64 {
        let at = self.world.scene().stage.table_from_stage_mm(stage_um);
        at.x.hypot(at.y) * 1e3
    }

    /// Every delivery so far, scored.
    pub fn deliveries(&self) -> Vec<DeliveryVerdict> {
        self.world
            .deliveries()
            .iter()
            .map(|d| self.score(d))
            .collect()
    }

    /// True while the stage and the pipette's manipulator both stand still.
    pub fn at_rest(&self) -> bool {
        let now = self.world.clock().now();
        !self.world.stage_is_moving_at(now) && !self.world.pipette_segment().is_moving_at(now)
    }

    /// Height of the pipette's tip above the focal plane now, µm.
    pub fn tip_height_um(&self) -> f64 {
        let tip = self.world.pipette_tip_mm_at(self.world.clock().now());
        (tip.z - self.world.scene().focal_plane_z_mm) * 1e3
    }

    /// Rig time since start, s.
    pub fn rig_time_s(&self) -> f64 {
        self.world.clock().now().as_secs_f64()
    }

    fn score(&self, d: &Delivery) -> DeliveryVerdict {
        let g = self.holder.gel_offset_mm;
        let [x, y, _] = d.tip_from_holder_mm;
        let from_gel_centre_mm = (x - g[0]).hypot(y - g[1]);
        let rim_clearance_um = (self.holder.gel_diameter_mm / 2.0 - from_gel_centre_mm) * 1e3;
        let success = d.device_released
            && d.into_gel
            && (MIN_DEPTH_UM..=MAX_DEPTH_UM).contains(&d.depth_um)
            && rim_clearance_um >= MIN_RIM_CLEARANCE_UM;
        DeliveryVerdict {
            released: d.device_released,
            into_gel: d.into_gel,
            depth_um: d.depth_um,
            rim_clearance_um,
            success,
        }
    }
}
