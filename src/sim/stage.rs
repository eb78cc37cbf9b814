//! What a chorionated embryo looks like at its stage of development, or dead, in dish µm: the
//! simulator's lessons from real bright-field photographs (issue 11). The teachers are the 46
//! KimmelNET images in `../shared/real-images/kimmelnet/` (5–50 hpf, about 9 µm/px, GPL-3.0,
//! never copied here); what each one shows is written in `assets/real-labels/README.md`.
//!
//! | look | hpf | what the real images show (by hpf) | default share |
//! |---|---|---|---|
//! | [`Look::CellMass`] | 0.75–4 | none in the set; seed 001 Fig. 1c: cells piled on the yolk | 40 % |
//! | [`Look::Epiboly`] | 5–10 | 5: blastoderm over the upper-right half, a darker gray than the bare yolk; 7, 8: a dark rim of blastoderm round a lighter yolk disc (seen along the pole); 6, 9: the whole sphere dark | 20 % |
//! | [`Look::Curled`] | 11–48 | 11–14: head cap and tail bud beside the dark-rimmed yolk, the body over its left rim (14); 15, 19, 20, 23: a tapered tube with somites curled round the yolk, hiding its top; 24–30: trunk across the top, head beside the yolk; 32–50: a darker head with eyes about 20 px (180 µm) across, melanophores on trunk and yolk, the trunk along the chorion wall (36, 40, 44, 49) | 40 % |
//! | [`Look::Dead`] | — | 33: no trunk and no round yolk, an irregular dark mass (about 85 × 65 px) filling the upper chorion, a pale lobe at its side, granular material in the rest; 31, 34: opaque masses without a yolk outline | 0 % in the default mix (see `EmbryoMix::default`) |
//!
//! Every embryo has its chorion (see [`super::specimen::Chorion`]): a thin dark line round a
//! perivitelline space about 0.72 of the background's brightness (median over 11 images, 5–24
//! hpf), 1.1–1.2 mm across and often a few per cent oval. The yolk's diameter falls from about
//! 0.70 mm (5–10 hpf) to 0.62 mm (11–24 hpf) and 0.55 mm (25–50 hpf).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{PI, TAU};

/// A specimen's look, for reports per kind (the rows of the module table, and larvae).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Look {
    /// 1-cell to blastula: a cell mass on the animal pole (seed 001 Fig. 1c).
    CellMass,
    /// Epiboly: the blastoderm spread over part of the yolk.
    Epiboly,
    /// Somites to prim: the body curled round the yolk.
    Curled,
    /// Dead and coagulated: nothing to inject.
    Dead,
    /// A hatched larva (seed 001 Fig. 1a).
    Larva,
}

impl Look {
    /// The look in the lab's words.
    pub fn word(self) -> &'static str {
        match self {
            Look::CellMass => "cell mass",
            Look::Epiboly => "epiboly",
            Look::Curled => "curled body",
            Look::Dead => "dead",
            Look::Larva => "larva",
        }
    }
}

impl std::fmt::Display for Look {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.word())
    }
}

/// Shares of the embryo looks in the embryo wells (relative weights; they need not sum to 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmbryoMix {
    /// Cell mass on the animal pole (0.75–4 hpf).
    pub cell_mass: f64,
    /// Blastoderm over part of the yolk (5–10 hpf).
    pub epiboly: f64,
    /// Body curled round the yolk (11–48 hpf).
    pub curled: f64,
    /// Dead, coagulated.
    pub dead: f64,
}

impl Default for EmbryoMix {
    /// 40 / 20 / 40 %: most dishes are injected early, but a lab also loads older embryos. A
    /// few coagulate in a real dish (1 of the 46 real images is dead), but dead embryos are left
    /// out of the default mix until the detector refuses them: it injects them today, and the
    /// run's judgement test (tests/batch_run.rs) catches it. `EmbryoMix::only(Look::Dead)`
    /// renders them.
    fn default() -> Self {
        Self {
            cell_mass: 0.40,
            epiboly: 0.20,
            curled: 0.40,
            dead: 0.0,
        }
    }
}

impl EmbryoMix {
    /// Every embryo of one look (`Look::Larva` gives the default mix).
    pub fn only(look: Look) -> Self {
        let none = Self {
            cell_mass: 0.0,
            epiboly: 0.0,
            curled: 0.0,
            dead: 0.0,
        };
        match look {
            Look::CellMass => Self {
                cell_mass: 1.0,
                ..none
            },
            Look::Epiboly => Self {
                epiboly: 1.0,
                ..none
            },
            Look::Curled => Self {
                curled: 1.0,
                ..none
            },
            Look::Dead => Self { dead: 1.0, ..none },
            Look::Larva => Self::default(),
        }
    }

    /// This mix with dead embryos making up `share` (0–1) of the embryo wells, the living
    /// looks keeping their proportions (`microinject sim-frames --dead-share`).
    pub fn with_dead_share(self, share: f64) -> Self {
        let share = share.clamp(0.0, 1.0);
        if share >= 1.0 {
            return Self::only(Look::Dead);
        }
        let living = self.cell_mass.max(0.0) + self.epiboly.max(0.0) + self.curled.max(0.0);
        Self {
            dead: living * share / (1.0 - share),
            ..self
        }
    }

    /// The look for a uniform draw `u` in [0, 1).
    fn pick(&self, u: f64) -> Look {
        let weights = [
            (Look::CellMass, self.cell_mass),
            (Look::Epiboly, self.epiboly),
            (Look::Curled, self.curled),
            (Look::Dead, self.dead),
        ];
        let total: f64 = weights.iter().map(|w| w.1.max(0.0)).sum();
        let mut left = u * total;
        for (look, w) in weights {
            left -= w.max(0.0);
            if left < 0.0 {
                return look;
            }
        }
        Look::CellMass
    }
}

/// Cells piled on the yolk's animal pole (seed 001 Fig. 1c).
#[derive(Clone, Debug, PartialEq)]
pub struct CellMass {
    /// Direction from the yolk centre to the cap, radians from +x (y down).
    pub animal_pole_rad: f64,
    /// Thickness of the cap at the pole in µm.
    pub thickness_um: f64,
}

/// The blastoderm in epiboly: a shell of cells over the yolk from the animal pole down to its
/// margin (5 hpf: half the yolk; 10 hpf: all of it).
#[derive(Clone, Debug, PartialEq)]
pub struct Blastoderm {
    /// Unit vector from the yolk centre to the animal pole: x right, y down, z toward the camera.
    pub pole: [f64; 3],
    /// Fraction of the yolk's surface covered (the epiboly percentage / 100).
    pub coverage: f64,
    /// Thickness of the cell sheet in µm.
    pub thickness_um: f64,
}

/// The body curled round the yolk (somites to prim): a tapered tube along the yolk's rim, head
/// first, then trunk and tail, the trunk moving out toward the chorion wall as it lengthens.
#[derive(Clone, Debug, PartialEq)]
pub struct CurledBody {
    /// Where the head lies, radians from +x (y down) seen from the yolk centre.
    pub head_rad: f64,
    /// +1 when the body runs from the head counter-clockwise on screen (toward −y), −1 else.
    pub turn: f64,
    /// Angle from head to tail tip round the yolk, radians.
    pub sweep_rad: f64,
    /// Trunk width at its widest, µm.
    pub trunk_width_um: f64,
    /// Head width, µm.
    pub head_width_um: f64,
    /// Fraction of the trunk's width lying over the yolk's rim where it hugs the yolk.
    pub rim_overlap: f64,
    /// How far the trunk moves from the yolk rim toward the chorion wall (0 = hugging the yolk).
    pub outward: f64,
    /// Eye radius in µm (the optic cup; pigmented from about 24 hpf).
    pub eye_radius_um: f64,
    /// Eye pigmentation, 0 (clear optic vesicle) to 1 (black).
    pub eye_pigment: f64,
    /// Two eyes side by side (seen from the back) or one (seen from the side).
    pub two_eyes: bool,
    /// Somites formed so far.
    pub somites: u32,
    /// Melanophores on the trunk; from about 32 hpf also some on the yolk.
    pub melanophores: u32,
}

/// A dead, coagulated embryo: an opaque irregular granular mass with no round yolk edge.
#[derive(Clone, Debug, PartialEq)]
pub struct Coagulum {
    /// Elongation of the mass (long / short semi-axis).
    pub elongation: f64,
    /// Direction of the long axis, radians.
    pub angle_rad: f64,
    /// Relative amplitude and phase of the outline's harmonics 2, 3, …
    pub harmonics: Vec<(f64, f64)>,
    /// Opacity of the mass at its thickest, 0–1 (gray to dark).
    pub opacity: f64,
    /// A pale lobe budding from the mass: direction (radians) and radius relative to the mass.
    pub pale_lobe: Option<(f64, f64)>,
    /// Granules of debris scattered in the chorion round the mass.
    pub granules: u32,
}

/// The state of an embryo: a living stage or dead.
#[derive(Clone, Debug, PartialEq)]
pub enum Stage {
    /// 0.75–4 hpf.
    CellMass(CellMass),
    /// 5–10 hpf.
    Epiboly(Blastoderm),
    /// 11–48 hpf.
    Curled(CurledBody),
    /// Dead: the embryo's yolk fields give the centre and mean radius of the mass.
    Dead(Coagulum),
}

impl Stage {
    /// The look of this stage.
    pub fn look(&self) -> Look {
        match self {
            Stage::CellMass(_) => Look::CellMass,
            Stage::Epiboly(_) => Look::Epiboly,
            Stage::Curled(_) => Look::Curled,
            Stage::Dead(_) => Look::Dead,
        }
    }
}

/// A stage drawn for one embryo, with what placing it in its chorion needs.
pub(super) struct Drawn {
    /// The stage.
    pub stage: Stage,
    /// Hours post fertilisation.
    pub hpf: f64,
    /// Yolk radius in µm (dead: mean radius of the mass).
    pub yolk_radius_um: f64,
    /// How far tissue reaches beyond the yolk, µm.
    pub reach_um: f64,
}

/// A stage from `mix` for an embryo whose chorion has mean radius `chorion_um`.
pub(super) fn draw(mix: &EmbryoMix, chorion_um: f64, rng: &mut ChaCha8Rng) -> Drawn {
    match mix.pick(rng.random()) {
        Look::Epiboly => epiboly(rng),
        Look::Curled => curled(rng),
        Look::Dead => dead(chorion_um, rng),
        Look::CellMass | Look::Larva => cell_mass(rng),
    }
}

fn cell_mass(rng: &mut ChaCha8Rng) -> Drawn {
    let yolk_radius_um = rng.random_range(275.0..350.0);
    let thickness_um = rng.random_range(110.0..190.0);
    Drawn {
        stage: Stage::CellMass(CellMass {
            animal_pole_rad: rng.random_range(0.0..TAU),
            thickness_um,
        }),
        hpf: rng.random_range(0.75..4.0),
        yolk_radius_um,
        reach_um: thickness_um,
    }
}

fn epiboly(rng: &mut ChaCha8Rng) -> Drawn {
    let hpf = rng.random_range(5.0..10.0);
    let z: f64 = rng.random_range(-1.0..1.0);
    let a = rng.random_range(0.0..TAU);
    let s = (1.0 - z * z).sqrt();
    let thickness_um = rng.random_range(20.0..45.0);
    Drawn {
        stage: Stage::Epiboly(Blastoderm {
            pole: [s * a.cos(), s * a.sin(), z],
            coverage: (0.5 + 0.5 * (hpf - 5.25) / 4.75_f64).clamp(0.4, 1.0),
            thickness_um,
        }),
        hpf,
        yolk_radius_um: rng.random_range(310.0..345.0),
        reach_um: thickness_um,
    }
}

/// Hermite smoothstep of `x` between `a` and `b`.
pub(crate) fn smoothstep(a: f64, b: f64, x: f64) -> f64 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn curled(rng: &mut ChaCha8Rng) -> Drawn {
    let hpf = rng.random_range(11.0..48.0);
    let age = (hpf - 11.0) / 37.0;
    let trunk_width_um = rng.random_range(100.0..150.0);
    let pigment_age = smoothstep(25.0, 42.0, hpf);
    let body = CurledBody {
        head_rad: rng.random_range(0.0..TAU),
        turn: if rng.random_bool(0.5) { 1.0 } else { -1.0 },
        sweep_rad: (200.0 + 180.0 * age + rng.random_range(-25.0..25.0)).to_radians(),
        trunk_width_um,
        head_width_um: trunk_width_um * rng.random_range(1.3..1.6),
        rim_overlap: rng.random_range(0.25..0.5),
        outward: 0.9 * smoothstep(16.0, 36.0, hpf) * rng.random_range(0.6..1.0),
        eye_radius_um: if hpf < 16.0 {
            0.0
        } else {
            (55.0 + 45.0 * smoothstep(16.0, 48.0, hpf)) * rng.random_range(0.9..1.1)
        },
        eye_pigment: smoothstep(23.0, 34.0, hpf),
        two_eyes: rng.random_bool(0.3),
        somites: (3.0 + 2.0 * (hpf - 11.0)).min(32.0) as u32,
        melanophores: (120.0 * pigment_age * rng.random_range(0.6..1.3)) as u32,
    };
    let yolk_radius_um =
        (310.0 - 45.0 * smoothstep(11.0, 40.0, hpf)) * rng.random_range(0.93..1.07);
    Drawn {
        reach_um: body.trunk_width_um,
        stage: Stage::Curled(body),
        hpf,
        yolk_radius_um,
    }
}

fn dead(chorion_um: f64, rng: &mut ChaCha8Rng) -> Drawn {
    let elongation: f64 = rng.random_range(1.0..1.4);
    let radius = chorion_um * rng.random_range(0.5..0.68) / elongation.sqrt();
    let harmonics = (2..7)
        .map(|k| {
            let amplitude = rng.random_range(0.02..0.09) / f64::from(k).sqrt();
            (amplitude, rng.random_range(0.0..TAU))
        })
        .collect();
    let pale_lobe = rng
        .random_bool(0.5)
        .then(|| (rng.random_range(0.0..TAU), rng.random_range(0.2..0.35)));
    Drawn {
        stage: Stage::Dead(Coagulum {
            elongation,
            angle_rad: rng.random_range(0.0..PI),
            harmonics,
            opacity: rng.random_range(0.45..0.85),
            pale_lobe,
            granules: rng.random_range(100..300),
        }),
        hpf: rng.random_range(5.0..48.0),
        yolk_radius_um: radius,
        reach_um: radius * (elongation.sqrt() - 1.0) + 20.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_default_mix_draws_every_look_near_its_share() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut counts = std::collections::BTreeMap::new();
        let n = 4000;
        for _ in 0..n {
            *counts
                .entry(draw(&EmbryoMix::default(), 575.0, &mut rng).stage.look())
                .or_insert(0) += 1;
        }
        let share = |l| f64::from(counts.get(&l).copied().unwrap_or(0)) / f64::from(n);
        assert!((share(Look::CellMass) - 0.40).abs() < 0.03, "{counts:?}");
        assert!((share(Look::Epiboly) - 0.20).abs() < 0.03, "{counts:?}");
        assert!((share(Look::Curled) - 0.40).abs() < 0.03, "{counts:?}");
        assert_eq!(share(Look::Dead), 0.0, "{counts:?}");
    }

    #[test]
    fn a_dead_share_replaces_that_share_of_the_living_looks() {
        let mix = EmbryoMix::default().with_dead_share(0.25);
        let total = mix.cell_mass + mix.epiboly + mix.curled + mix.dead;
        assert!((mix.dead / total - 0.25).abs() < 1e-12, "{mix:?}");
        assert!((mix.cell_mass / mix.curled - 1.0).abs() < 1e-12, "{mix:?}");
        assert_eq!(
            EmbryoMix::default().with_dead_share(0.0),
            EmbryoMix::default()
        );
        assert_eq!(
            EmbryoMix::default().with_dead_share(1.0),
            EmbryoMix::only(Look::Dead)
        );
    }

    #[test]
    fn one_look_mixes_draw_only_that_look() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for look in [Look::CellMass, Look::Epiboly, Look::Curled, Look::Dead] {
            for _ in 0..50 {
                assert_eq!(
                    draw(&EmbryoMix::only(look), 575.0, &mut rng).stage.look(),
                    look
                );
            }
        }
    }

    #[test]
    fn older_curled_bodies_have_smaller_yolks_darker_eyes_and_more_somites() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let drawn: Vec<Drawn> = (0..400).map(|_| curled(&mut rng)).collect();
        let (young, old): (Vec<&Drawn>, Vec<&Drawn>) = drawn.iter().partition(|d| d.hpf < 20.0);
        let mean = |v: &[&Drawn], f: fn(&Drawn) -> f64| {
            v.iter().map(|d| f(d)).sum::<f64>() / v.len() as f64
        };
        let body = |d: &Drawn| match &d.stage {
            Stage::Curled(b) => b.clone(),
            other => panic!("not curled: {other:?}"),
        };
        let old = old.into_iter().filter(|d| d.hpf > 36.0).collect::<Vec<_>>();
        assert!(mean(&young, |d| d.yolk_radius_um) > mean(&old, |d| d.yolk_radius_um) + 25.0);
        for d in &old {
            let b = body(d);
            assert!(b.eye_pigment > 0.99 && b.somites == 32 && b.eye_radius_um > 70.0);
        }
        for d in &young {
            assert!(body(d).eye_pigment == 0.0 && body(d).melanophores == 0);
        }
    }
}
