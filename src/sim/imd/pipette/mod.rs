//! The nano injector of the simulated IMD rig (seed 000 II-A, III-D, Fig. 3 and 7): an RWD
//! R-480-like nano injector with a pulled glass pipette, carried by the second micromanipulator,
//! the pipette's image in the stereoscope (with a defocus that grows along the tilted glass) and
//! in the context cameras, the agarose gel giving way under the tip, and the device it delivers.
//!
//! Geometry (table frame, mm, z up): the pipette's axis leaves the tip upwards at
//! `elevation_deg` towards `azimuth_deg` (60°: towards table +x and more +y, so in the stereoscope image the
//! glass comes in from the upper right and the tip points to the lower left, the "bottom-left
//! extremity" of seed 000 III-D). The manipulator's axes are the table's; where its zero puts
//! the tip is the mounting error the software must not rely on (seed 000 III-D).
//!
//! Split by concern: `manipulator` the injector's manipulator as a device role, `injector` the
//! nano injector, `gel` the contact truth and the dimple, `stereo` the stereoscope's view (the
//! context cameras draw the injector in `context_view`).

pub mod gel;
pub mod injector;
pub mod manipulator;
pub mod stereo;

pub use injector::{Delivery, SimNanoInjector};
pub use manipulator::SimPipetteManipulator;

use nalgebra::Vector3;

/// A pulled glass pipette on the nano injector, as mounted (truth, seed 000 Fig. 3 and 9).
#[derive(Clone, Debug, PartialEq)]
pub struct PipetteMount {
    /// The tip in the table frame, mm, with the manipulator at its coordinates 0.
    pub tip_at_zero_mm: [f64; 3],
    /// Angle of the pipette's axis above the table plane, degrees.
    pub elevation_deg: f64,
    /// Direction (in the table plane, from +x towards +y) the axis leaves the tip to, degrees.
    pub azimuth_deg: f64,
    /// Outer diameter of the glass at the tip, µm.
    pub tip_diameter_um: f64,
    /// Outer diameter of the capillary the pipette was pulled from, µm.
    pub capillary_diameter_um: f64,
    /// Length over which the taper widens towards the capillary (exponential scale), µm.
    pub taper_um: f64,
    /// Inner over outer diameter of the glass wall.
    pub bore_ratio: f64,
}

impl Default for PipetteMount {
    /// A 40 µm tip pulled from a 1.0 mm capillary (inner/outer 0.58, borosilicate), 35° above
    /// the table, coming from behind the stereoscope (away from the context cameras, whose view
    /// of the markers it must not cover); parked with its tip 6 mm above the default focal plane
    /// and just outside the stereoscope's field (5.3 mm behind its axis).
    fn default() -> Self {
        Self {
            tip_at_zero_mm: [2.1, 5.3, 86.0],
            elevation_deg: 35.0,
            azimuth_deg: 60.0,
            tip_diameter_um: 40.0,
            capillary_diameter_um: 1000.0,
            taper_um: 1500.0,
            bore_ratio: 0.58,
        }
    }
}

impl PipetteMount {
    /// The tip in the table frame (mm) with the manipulator at `manipulator_um`.
    pub fn tip_mm(&self, manipulator_um: [f64; 3]) -> Vector3<f64> {
        Vector3::from(self.tip_at_zero_mm) + Vector3::from(manipulator_um) * 1e-3
    }

    /// Unit vector along the axis from the tip towards the injector.
    pub fn axis(&self) -> Vector3<f64> {
        let (se, ce) = self.elevation_deg.to_radians().sin_cos();
        let (sa, ca) = self.azimuth_deg.to_radians().sin_cos();
        Vector3::new(ce * ca, ce * sa, se)
    }

    /// Outer radius of the glass in µm at `s_um` along the axis from the tip (seed 000 Fig. 3's
    /// pulled taper): from half the tip diameter towards half the capillary's, exponentially.
    pub fn radius_um(&self, s_um: f64) -> f64 {
        let (r0, r1) = (self.tip_diameter_um / 2.0, self.capillary_diameter_um / 2.0);
        r1 - (r1 - r0) * (-s_um.max(0.0) / self.taper_um).exp()
    }
}
