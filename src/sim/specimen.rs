//! Simulated specimens in dish µm: chorionated embryos (seed 001 Fig. 1c) at a stage of
//! development or dead ([`super::stage`]), and 2 dpf larvae (seed 001 Fig. 1a), each with seeded
//! variation of position in its groove, rotation and size.

use super::stage::{self, EmbryoMix, Look, Stage};
use crate::layout::{SampleKind, Well};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The chorion, the egg's envelope round an embryo until it hatches (48–72 hpf): a thin shell,
/// nearly transparent but dark at its edge where the line of sight runs along it, 1.1–1.2 mm
/// across and often a few per cent oval (the 46 real images: median 1.15 mm, 2–4 px of 127 oval).
#[derive(Clone, Debug, PartialEq)]
pub struct Chorion {
    /// Centre in dish µm.
    pub center_um: [f64; 2],
    /// Semi-axes in µm, the first along `angle_rad`.
    pub semi_axes_um: [f64; 2],
    /// Direction of the first semi-axis, radians from +x (y down).
    pub angle_rad: f64,
    /// Shell thickness in µm (5–10).
    pub thickness_um: f64,
    /// Fraction of the light it lets through at its centre, where the line of sight crosses
    /// the shell twice (the real perivitelline space: about 0.72 of the background).
    pub transmittance: f64,
}

impl Chorion {
    /// Mean radius in µm.
    pub fn mean_radius_um(&self) -> f64 {
        (self.semi_axes_um[0] + self.semi_axes_um[1]) / 2.0
    }

    /// Distance in µm from the inside point `from_um` along the direction `rad` to the inner
    /// face of the shell.
    pub fn distance_to_wall_um(&self, from_um: [f64; 2], rad: f64) -> f64 {
        let (s, c) = self.angle_rad.sin_cos();
        let to_local = |v: [f64; 2]| [c * v[0] + s * v[1], -s * v[0] + c * v[1]];
        let [a, b] = self.semi_axes_um.map(|r| r - self.thickness_um);
        let p = to_local([
            from_um[0] - self.center_um[0],
            from_um[1] - self.center_um[1],
        ]);
        let d = to_local([rad.cos(), rad.sin()]);
        let (p, d) = ([p[0] / a, p[1] / b], [d[0] / a, d[1] / b]);
        let qa = d[0] * d[0] + d[1] * d[1];
        let qb = p[0] * d[0] + p[1] * d[1];
        let qc = p[0] * p[0] + p[1] * p[1] - 1.0;
        ((qb * qb - qa * qc).max(0.0).sqrt() - qb) / qa
    }
}

/// A chorionated embryo seen from above (seed 001 Fig. 1c): the chorion, the perivitelline
/// space, and inside it off-centre the yolk with the embryo at its [`Stage`], or a dead mass.
#[derive(Clone, Debug, PartialEq)]
pub struct Embryo {
    /// The chorion.
    pub chorion: Chorion,
    /// Yolk centre in dish µm, off the chorion centre (dead: the centre of the coagulated mass).
    pub yolk_center_um: [f64; 2],
    /// Yolk radius in µm, 0.55–0.7 mm diameter by stage (dead: the mass's mean radius).
    pub yolk_radius_um: f64,
    /// Hours post fertilisation at 28.5 °C.
    pub hpf: f64,
    /// Stage of development, or dead.
    pub stage: Stage,
    /// Seed of the yolk and cell texture, fixed per specimen so it is the same in every frame.
    pub texture_seed: u64,
}

/// A 2 dpf larva seen from above (seed 001 Fig. 1a): head with two eyes, round yolk sac behind
/// the head, tapering yolk extension, transparent tail with notochord and pigment.
#[derive(Clone, Debug, PartialEq)]
pub struct Larva {
    /// Tip of the snout in dish µm.
    pub snout_um: [f64; 2],
    /// Direction from the snout toward the tail, radians from +x (y down): ≈ +90° head up.
    pub axis_rad: f64,
    /// Snout-to-tail length in µm (2.6–3.2 mm).
    pub length_um: f64,
    /// Yolk-sac centre in dish µm, on the body axis.
    pub yolk_center_um: [f64; 2],
    /// Yolk-sac radius in µm (0.4–0.55 mm diameter).
    pub yolk_radius_um: f64,
    /// Eye radius in µm.
    pub eye_radius_um: f64,
    /// Half-width of the head across the eyes in µm.
    pub head_half_width_um: f64,
    /// Seed of the pigment and yolk texture, fixed per specimen.
    pub texture_seed: u64,
}

impl Larva {
    /// Dish point `along_um` from the snout down the body axis and `lateral_um` to its right.
    pub fn body_point_um(&self, along_um: f64, lateral_um: f64) -> [f64; 2] {
        let (s, c) = self.axis_rad.sin_cos();
        [
            self.snout_um[0] + c * along_um - s * lateral_um,
            self.snout_um[1] + s * along_um + c * lateral_um,
        ]
    }

    /// Distance of the yolk-sac centre from the snout along the axis, in µm.
    pub fn yolk_along_um(&self) -> f64 {
        let d = [
            self.yolk_center_um[0] - self.snout_um[0],
            self.yolk_center_um[1] - self.snout_um[1],
        ];
        d[0].hypot(d[1])
    }
}

/// The body of a specimen.
#[derive(Clone, Debug, PartialEq)]
pub enum Body {
    /// A chorionated embryo (seed 001 Fig. 1c).
    Embryo(Embryo),
    /// A 2 dpf larva (seed 001 Fig. 1a).
    Larva(Larva),
}

/// One specimen in one MAM well (seed 001 Fig. 4–5).
#[derive(Clone, Debug, PartialEq)]
pub struct Specimen {
    /// The well (m, n), 1-based as in seed 001 Fig. 5.
    pub well: (u32, u32),
    /// What the well's zone holds.
    pub kind: SampleKind,
    /// The specimen's anatomy in dish µm.
    pub body: Body,
}

impl Specimen {
    /// The injection target in dish µm: the yolk centre, for embryos the yolk ball inside the
    /// chorion and for larvae the yolk sac; this is the centre of the largest circle that seed
    /// 001's recognition (Fig. 1a-viii, Fig. 1c) returns and where the needle is aimed. `None`
    /// for a dead embryo: there is nothing to inject.
    pub fn target_um(&self) -> Option<[f64; 2]> {
        self.yolk_um().map(|(center, _)| center)
    }

    /// The yolk's centre in dish µm and radius in µm; `None` for a dead embryo.
    pub fn yolk_um(&self) -> Option<([f64; 2], f64)> {
        match &self.body {
            Body::Embryo(e) if e.stage.look() == Look::Dead => None,
            Body::Embryo(e) => Some((e.yolk_center_um, e.yolk_radius_um)),
            Body::Larva(l) => Some((l.yolk_center_um, l.yolk_radius_um)),
        }
    }

    /// Where the specimen is in dish µm: the yolk centre, or the dead mass's centre.
    pub fn center_um(&self) -> [f64; 2] {
        match &self.body {
            Body::Embryo(e) => e.yolk_center_um,
            Body::Larva(l) => l.yolk_center_um,
        }
    }

    /// What it looks like.
    pub fn look(&self) -> Look {
        match &self.body {
            Body::Embryo(e) => e.stage.look(),
            Body::Larva(_) => Look::Larva,
        }
    }

    /// Bounding box `[x_min, y_min, x_max, y_max]` in dish µm: the chorion for embryos, the whole
    /// body with its yolk sac for larvae (the yellow box of seed 001 Fig. 1a-viii, 1c).
    pub fn bbox_um(&self) -> [f64; 4] {
        match &self.body {
            Body::Embryo(e) => {
                let [x, y] = e.chorion.center_um;
                let r = e.chorion.semi_axes_um[0].max(e.chorion.semi_axes_um[1]);
                [x - r, y - r, x + r, y + r]
            }
            Body::Larva(l) => {
                let w = l.yolk_radius_um.max(l.head_half_width_um);
                let ends = [l.body_point_um(0.0, 0.0), l.body_point_um(l.length_um, 0.0)];
                [
                    ends[0][0].min(ends[1][0]) - w,
                    ends[0][1].min(ends[1][1]) - w,
                    ends[0][0].max(ends[1][0]) + w,
                    ends[0][1].max(ends[1][1]) + w,
                ]
            }
        }
    }
}

/// A specimen for `well` with variation drawn from `rng`; embryos' looks from `mix`.
pub(super) fn generate(well: &Well, mix: &EmbryoMix, rng: &mut ChaCha8Rng) -> Specimen {
    let body = match well.kind {
        SampleKind::Embryo => Body::Embryo(embryo(well, mix, rng)),
        SampleKind::LarvaHeadUp => Body::Larva(larva(well, true, rng)),
        SampleKind::LarvaHeadDown => Body::Larva(larva(well, false, rng)),
    };
    Specimen {
        well: (well.m, well.n),
        kind: well.kind,
        body,
    }
}

fn embryo(well: &Well, mix: &EmbryoMix, rng: &mut ChaCha8Rng) -> Embryo {
    let mean_radius_um = rng.random_range(550.0..600.0);
    let oval = rng.random_range(0.0..0.03);
    let semi_axes_um = [mean_radius_um * (1.0 + oval), mean_radius_um * (1.0 - oval)];
    let room =
        (well.groove.width_um.min(well.groove.length_um) / 2.0 - semi_axes_um[0] - 15.0).max(0.0);
    let chorion = Chorion {
        center_um: offset(well.center_um, room * rng.random::<f64>().sqrt(), rng),
        semi_axes_um,
        angle_rad: rng.random_range(0.0..std::f64::consts::PI),
        thickness_um: rng.random_range(5.0..10.0),
        transmittance: rng.random_range(0.68..0.8),
    };
    let drawn = stage::draw(mix, mean_radius_um, rng);
    let inner = semi_axes_um[1] - chorion.thickness_um;
    let slack = (inner - drawn.yolk_radius_um - drawn.reach_um - 20.0).max(0.0);
    let yolk_center_um = offset(chorion.center_um, slack * rng.random_range(0.3..1.0), rng);
    Embryo {
        chorion,
        yolk_center_um,
        yolk_radius_um: drawn.yolk_radius_um,
        hpf: drawn.hpf,
        stage: drawn.stage,
        texture_seed: rng.random(),
    }
}

fn larva(well: &Well, head_up: bool, rng: &mut ChaCha8Rng) -> Larva {
    let length_um = rng.random_range(2600.0..3200.0);
    let yolk_radius_um = rng.random_range(200.0..275.0);
    let head_half_width_um = rng.random_range(215.0..245.0);
    let tilt = rng.random_range(-5.0_f64..5.0).to_radians();
    let axis_rad = if head_up { 90.0_f64 } else { -90.0 }.to_radians() + tilt;
    let lateral_room = (well.groove.width_um / 2.0 - yolk_radius_um - 20.0).max(0.0);
    let axial_room = ((well.groove.length_um - length_um) / 2.0 - 40.0).max(0.0);
    let lateral = rng.random_range(-1.0..=1.0) * lateral_room;
    let axial = rng.random_range(-1.0..=1.0) * axial_room;
    let (s, c) = axis_rad.sin_cos();
    let mid = [
        well.center_um[0] + lateral + c * axial,
        well.center_um[1] + s * axial,
    ];
    let snout_um = [mid[0] - c * length_um / 2.0, mid[1] - s * length_um / 2.0];
    let yolk_along = 420.0 + yolk_radius_um + rng.random_range(-20.0..40.0);
    let yolk_center_um = [snout_um[0] + c * yolk_along, snout_um[1] + s * yolk_along];
    Larva {
        snout_um,
        axis_rad,
        length_um,
        yolk_center_um,
        yolk_radius_um,
        eye_radius_um: rng.random_range(100.0..125.0),
        head_half_width_um,
        texture_seed: rng.random(),
    }
}

fn offset(p: [f64; 2], distance: f64, rng: &mut ChaCha8Rng) -> [f64; 2] {
    let a = rng.random_range(0.0..std::f64::consts::TAU);
    [p[0] + distance * a.cos(), p[1] + distance * a.sin()]
}
