//! Parameters of the yolk/embryo-centre pipeline (seed 001 Fig. 1), read from TOML.

use serde::{Deserialize, Serialize};

use super::background::Polarity;
use super::morphology::DilationMode;
use super::threshold::ThresholdMode;

/// Every knob of [`super::detect_yolk`]. `Default` is the seed's spine (Kapur, 9×9 × 11) plus the
/// robustness steps; [`YolkParams::paper`] is the seed's method alone (seed 001 Fig. 1a).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct YolkParams {
    /// Global threshold rule (seed 001 eq. 2–9 for `kapur`).
    pub threshold: ThresholdMode,
    /// Specimen darker or brighter than the background, or decided per frame.
    pub polarity: Polarity,
    /// Side of the opening square of the low-pass filter, px (seed 001 Fig. 1a-v); ≤ 1 = off.
    pub filter_kernel_px: i32,
    /// Side of the dilation square, px (seed 001 eq. 11: 9).
    pub dilation_kernel_px: i32,
    /// Number of dilations (seed 001: 11); 0 = no dilation (Fig. 2b).
    pub dilation_iterations: i32,
    /// Iterated squares or the one equivalent large square (bit-identical).
    pub dilation_mode: DilationMode,
    /// Pixel scale of the camera at the sample, µm per px.
    pub um_per_px: f64,
    /// Expected yolk diameter (embryo yolk or larval yolk ball), `[min, max]` in µm.
    pub yolk_diameter_um: [f64; 2],
    /// Smallest foreground area (before dilation) of a region of interest, µm².
    pub min_region_area_um2: f64,
    /// Largest foreground area (before dilation) of a region, as a fraction of the frame.
    pub max_region_fraction: f64,
    /// How many of the largest regions the yolk test examines (1 = the seed's largest only).
    pub regions_examined: usize,
    /// HoughCircles inverse accumulator resolution (dimensionless, ≥ 1).
    pub hough_dp: f64,
    /// HoughCircles minimum distance between centres, px; `None` = the smallest yolk radius.
    pub hough_min_dist_px: Option<f64>,
    /// HoughCircles Canny high threshold, gray levels.
    pub hough_param1: f64,
    /// HoughCircles accumulator threshold, votes (lower finds more circles).
    pub hough_param2: f64,
    /// HoughCircles radius range `[min, max]`, px; `None` = from `yolk_diameter_um`/`um_per_px`.
    pub hough_radius_px: Option<[i32; 2]>,
    /// Pixel scale of the circle search (HoughCircles, blob candidates, yolk contrast), µm per
    /// px: the working-scale images are shrunk to it once per frame by area averaging when it
    /// is coarser than the working scale; radii and `hough_min_dist_px` scale with it
    /// (`hough_param2` is counted at this scale). Default 10 µm/px, the working scale.
    pub circle_search_um_per_px: f64,
    /// Working scale of the whole pipeline, µm per px: a finer frame is shrunk to it by area
    /// averaging first (positions are mapped back to frame pixels, step images enlarged to
    /// the frame); ≤ `um_per_px` = full resolution. The pixel-sized parameters (filter, 9×9
    /// dilation, Hough) apply at this scale. Default 10 µm/px: the scale of the real
    /// KimmelNET images the robustness steps were developed on (9 µm/px), and every frame is
    /// searched at one scale whatever its camera (speed step, issue 13: a 1280 × 1024 frame at
    /// 5 µm/px is a quarter of the pixels).
    pub work_um_per_px: f64,
    /// Flatten the background (median estimate) before thresholding.
    pub flatten: bool,
    /// Flatten against the bright envelope (grey closing) under dark specimens, or the dark
    /// envelope over bright ones, instead of the median: holds when specimens fill most of
    /// the frame.
    pub flatten_envelope: bool,
    /// Window of the background estimate, µm (larger than the specimen's width).
    pub flatten_window_um: f64,
    /// Gaussian σ smoothing the background estimate, µm.
    pub flatten_sigma_um: f64,
    /// Noise floor in σ: `K` is at least this many noise σ when flattening, and the auto
    /// polarity rule ignores residuals below it.
    pub noise_floor_sigmas: f64,
    /// Ceiling in noise σ for `K` when flattening (Kapur/Otsu may split the specimen's tail and
    /// leave the yolk below `K`); ≤ 0 = no ceiling.
    pub threshold_ceiling_sigmas: f64,
    /// Remove border-hugging components and long thin structures (groove walls, dish edges,
    /// fibres) before the dilation can merge them with the specimen.
    pub reject_walls: bool,
    /// A component whose bounding box is at least this long (diagonal), µm, keeps only its
    /// parts thicker than half the smallest yolk diameter.
    pub wall_length_um: f64,
    /// A component lying along at least this fraction of one frame side is a wall.
    pub wall_border_fraction: f64,
    /// Pixel scale at which the thick parts of long components are found, µm per px: the
    /// component's mask is shrunk to it by area averaging for the disk opening, which
    /// approximates the full-resolution opening to about one px of this scale at the edge;
    /// ≤ `um_per_px` = full resolution.
    pub wall_opening_um_per_px: f64,
    /// Choose the circle by yolk contrast (dark and coloured) instead of the largest one.
    pub yolk_test: bool,
    /// Weight of colour (chroma, `max − min` of B, G, R) against darkness in the yolk map, 0..=1.
    pub chroma_weight: f64,
    /// Smallest yolk contrast (mean yolk map inside minus around a candidate), gray levels.
    pub min_yolk_contrast: f64,
    /// The frame's chroma tint is the median over every n-th pixel of every n-th row, px
    /// (a sample of the whole frame's chroma distribution; 1 = every pixel).
    pub tint_sample_step: i32,
    /// Choose among the circles by their yolk rim and refit the winner to it (robustness
    /// step, [`super::rim_choice`]); off = the largest contrasted circle.
    pub rim_fit: bool,
    /// Gaussian σ before the rim's gradient, µm.
    pub rim_smooth_um: f64,
    /// HoughCircles accumulator threshold of the rim candidates on the contrast image, votes
    /// (low: the rim score, not the vote count, decides).
    pub rim_hough_votes: f64,
    /// How many of the most voted rim candidates each region offers.
    pub rim_candidates: usize,
    /// A rival specimen nearer the expected centre wins when its rim scores at least this
    /// fraction of the best.
    pub rival_fraction: f64,
    /// Where the target is expected, px in the frame (the groove or well centre); `None` =
    /// the frame centre.
    pub expected_center_px: Option<[f64; 2]>,
    /// Side of the square searched around the expected centre besides the regions, µm.
    pub expected_window_um: f64,
    /// Smallest fraction of a candidate's inner disc that must be specimen (thresholded).
    pub min_foreground_fraction: f64,
    /// Smallest fraction of the chosen circle along which a yolk edge must be seen.
    pub min_rim_coverage: f64,
    /// Gray level at or below which a pixel counts as black (sensor black level).
    pub black_level: u8,
    /// The chosen disc is refused as opaque when at least this fraction of it is black.
    pub max_black_fraction: f64,
}

impl Default for YolkParams {
    fn default() -> Self {
        Self {
            threshold: ThresholdMode::Kapur,
            polarity: Polarity::Auto,
            filter_kernel_px: 5,
            dilation_kernel_px: 9,
            dilation_iterations: 11,
            dilation_mode: DilationMode::SingleLarge,
            um_per_px: 5.0,
            yolk_diameter_um: [300.0, 900.0],
            min_region_area_um2: 20_000.0,
            max_region_fraction: 0.5,
            regions_examined: 3,
            hough_dp: 1.5,
            hough_min_dist_px: None,
            hough_param1: 80.0,
            hough_param2: 40.0,
            hough_radius_px: None,
            circle_search_um_per_px: 10.0,
            work_um_per_px: 10.0,
            flatten: true,
            flatten_envelope: true,
            flatten_window_um: 1100.0,
            flatten_sigma_um: 150.0,
            noise_floor_sigmas: 3.0,
            threshold_ceiling_sigmas: 5.0,
            reject_walls: true,
            wall_length_um: 2000.0,
            wall_border_fraction: 0.25,
            wall_opening_um_per_px: 12.0,
            yolk_test: true,
            chroma_weight: 0.5,
            min_yolk_contrast: 8.0,
            tint_sample_step: 2,
            rim_fit: true,
            rim_smooth_um: 13.5,
            rim_hough_votes: 10.0,
            rim_candidates: 80,
            rival_fraction: 0.7,
            expected_center_px: None,
            expected_window_um: 1400.0,
            min_foreground_fraction: 0.25,
            min_rim_coverage: 0.0,
            black_level: 10,
            max_black_fraction: 0.95,
        }
    }
}

impl YolkParams {
    /// The seed's method alone (seed 001 Fig. 1a): no flattening, no wall rejection, the
    /// largest region and the largest circle in it.
    pub fn paper() -> Self {
        Self {
            flatten: false,
            reject_walls: false,
            yolk_test: false,
            regions_examined: 1,
            rim_fit: false,
            ..Self::default()
        }
    }

    /// Checks ranges; the error names the field. Upper bounds keep one frame's work bounded (a
    /// hostile parameter file cannot ask for a billion dilations: issue 13).
    pub fn validate(&self) -> Result<(), String> {
        let [d_min, d_max] = self.yolk_diameter_um;
        let within = |v: f64, lo: f64, hi: f64| v.is_finite() && (lo..=hi).contains(&v);
        let checks = [
            (
                within(self.um_per_px, 1e-3, 1000.0),
                "um_per_px must lie in 0.001..=1000",
            ),
            (
                within(d_min, 1.0, 20_000.0) && within(d_max, d_min, 20_000.0),
                "yolk_diameter_um must be [min, max] with 1 ≤ min ≤ max ≤ 20000",
            ),
            (
                (1..=255).contains(&self.filter_kernel_px),
                "filter_kernel_px must lie in 1..=255",
            ),
            (
                (1..=255).contains(&self.dilation_kernel_px),
                "dilation_kernel_px must lie in 1..=255",
            ),
            (
                (0..=100).contains(&self.dilation_iterations),
                "dilation_iterations must lie in 0..=100",
            ),
            (
                within(self.min_region_area_um2, 0.0, 1e9),
                "min_region_area_um2 must lie in 0..=1e9",
            ),
            (
                within(self.max_region_fraction, 1e-6, 1.0),
                "max_region_fraction must lie in (0, 1]",
            ),
            (
                (1..=64).contains(&self.regions_examined),
                "regions_examined must lie in 1..=64",
            ),
            (
                within(self.hough_dp, 1.0, 16.0),
                "hough_dp must lie in 1..=16",
            ),
            (
                self.hough_min_dist_px.is_none_or(|d| within(d, 1.0, 1e5)),
                "hough_min_dist_px must lie in 1..=100000",
            ),
            (
                within(self.hough_param1, 1e-3, 1e4) && within(self.hough_param2, 1e-3, 1e4),
                "hough_param1/2 must lie in 0.001..=10000",
            ),
            (
                within(self.circle_search_um_per_px, 0.0, 1000.0)
                    && within(self.wall_opening_um_per_px, 0.0, 1000.0),
                "circle_search_um_per_px and wall_opening_um_per_px must lie in 0..=1000",
            ),
            (
                within(self.work_um_per_px, 1e-3, 1000.0),
                "work_um_per_px must lie in 0.001..=1000",
            ),
            (
                within(self.flatten_window_um, 1.0, 100_000.0)
                    && within(self.flatten_sigma_um, 0.0, 100_000.0),
                "flatten_window_um must lie in 1..=100000 and flatten_sigma_um in 0..=100000",
            ),
            (
                within(self.noise_floor_sigmas, 0.0, 100.0)
                    && within(self.threshold_ceiling_sigmas, 0.0, 100.0),
                "noise_floor_sigmas and threshold_ceiling_sigmas must lie in 0..=100",
            ),
            (
                within(self.wall_length_um, 0.0, 1e6)
                    && within(self.wall_border_fraction, 0.0, 1.0),
                "wall_length_um must lie in 0..=1e6 and wall_border_fraction in 0..=1",
            ),
            (
                within(self.chroma_weight, 0.0, 1.0),
                "chroma_weight must lie in 0..=1",
            ),
            (
                within(self.min_yolk_contrast, -255.0, 255.0),
                "min_yolk_contrast must lie in -255..=255",
            ),
            (
                (1..=64).contains(&self.tint_sample_step),
                "tint_sample_step must lie in 1..=64",
            ),
            (
                within(self.rim_smooth_um, 0.0, 1000.0) && within(self.rim_hough_votes, 1e-3, 1e4),
                "rim_smooth_um must lie in 0..=1000 and rim_hough_votes in 0.001..=10000",
            ),
            (
                self.rim_candidates <= 1000,
                "rim_candidates must be at most 1000",
            ),
            (
                self.expected_center_px
                    .is_none_or(|c| c.iter().all(|v| within(*v, -1e6, 1e6))),
                "expected_center_px must be finite",
            ),
            (
                within(self.expected_window_um, 0.0, 1e6),
                "expected_window_um must lie in 0..=1e6",
            ),
            (
                [
                    self.rival_fraction,
                    self.min_foreground_fraction,
                    self.min_rim_coverage,
                    self.max_black_fraction,
                ]
                .iter()
                .all(|v| within(*v, 0.0, 1.0)),
                "rival_fraction, min_foreground_fraction, min_rim_coverage and \
                 max_black_fraction must lie in 0..=1",
            ),
        ];
        if let Some((_, message)) = checks.iter().find(|(ok, _)| !ok) {
            return Err((*message).to_string());
        }
        match self.hough_radius_px {
            Some([lo, hi]) if lo < 1 || hi < lo || hi > 100_000 => {
                Err("hough_radius_px must be [min, max], 1 ≤ min ≤ max ≤ 100000".into())
            }
            _ => Ok(()),
        }
    }

    /// Expected yolk radius range in px, from `yolk_diameter_um` and `um_per_px`.
    pub fn yolk_radius_px(&self) -> [f64; 2] {
        self.yolk_diameter_um.map(|d| 0.5 * d / self.um_per_px)
    }

    /// HoughCircles radius range in px: `hough_radius_px`, or the expected yolk radii.
    pub fn hough_radius_range_px(&self) -> [i32; 2] {
        self.hough_radius_px.unwrap_or_else(|| {
            let [lo, hi] = self.yolk_radius_px();
            [(lo.floor() as i32).max(1), (hi.ceil() as i32).max(2)]
        })
    }

    /// Frame px per px of the circle search (≥ 1), from `circle_search_um_per_px`.
    pub fn circle_search_shrink(&self) -> f64 {
        (self.circle_search_um_per_px / self.um_per_px).max(1.0)
    }

    /// Smallest foreground area of a region of interest, px².
    pub fn min_region_area_px(&self) -> f64 {
        self.min_region_area_um2 / (self.um_per_px * self.um_per_px)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_sizes_follow_the_pixel_scale() {
        let params = YolkParams {
            um_per_px: 5.0,
            ..YolkParams::default()
        };
        assert_eq!(params.yolk_radius_px(), [30.0, 90.0]);
        assert_eq!(params.hough_radius_range_px(), [30, 90]);
        assert!((params.min_region_area_px() - 800.0).abs() < 1e-9);
    }

    #[test]
    fn defaults_pass_and_each_out_of_range_field_is_named() {
        assert_eq!(YolkParams::default().validate(), Ok(()));
        assert_eq!(YolkParams::paper().validate(), Ok(()));
        let bad: [(&str, YolkParams); 6] = [
            (
                "dilation_iterations",
                YolkParams {
                    dilation_iterations: i32::MAX,
                    ..YolkParams::default()
                },
            ),
            (
                "um_per_px",
                YolkParams {
                    um_per_px: f64::NAN,
                    ..YolkParams::default()
                },
            ),
            (
                "flatten_window_um",
                YolkParams {
                    flatten_window_um: f64::INFINITY,
                    ..YolkParams::default()
                },
            ),
            (
                "rim_candidates",
                YolkParams {
                    rim_candidates: usize::MAX,
                    ..YolkParams::default()
                },
            ),
            (
                "min_rim_coverage",
                YolkParams {
                    min_rim_coverage: 1.5,
                    ..YolkParams::default()
                },
            ),
            (
                "hough_radius_px",
                YolkParams {
                    hough_radius_px: Some([1, i32::MAX]),
                    ..YolkParams::default()
                },
            ),
        ];
        for (field, params) in bad {
            let message = params.validate().expect_err(field);
            assert!(message.contains(field), "{field}: {message}");
        }
    }
}
