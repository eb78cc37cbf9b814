//! The GenICam pixel formats the Aravis driver takes, by their PFNC names (GenICam Pixel Format
//! Naming Convention), and the one conversion of a camera buffer into the BGR image of a
//! [`crate::devices::Frame`] (PROTOCOLS.md "Cameras"). Sans-IO: bytes in, a new `Mat` out; the
//! buffer is read in place through a `Mat` header, so each format costs one OpenCV pass over the
//! frame (two for Mono16: down to 8 bits, then to BGR).

use opencv::core::{CV_8U, Mat, Vec3b};
use opencv::imgproc;
use opencv::prelude::*;

/// A pixel format the driver converts, named as the camera's `PixelFormat` feature names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelFormat {
    /// 8-bit gray, the microscope's usual format (the default).
    Mono8,
    /// 16-bit gray, little-endian; its top 8 bits are kept.
    Mono16,
    /// 8-bit red, green, blue.
    Rgb8,
    /// 8-bit blue, green, red.
    Bgr8,
    /// 8-bit raw Bayer mosaic, red at the top-left (RGGB).
    BayerRg8,
    /// 8-bit raw Bayer mosaic, GRBG.
    BayerGr8,
    /// 8-bit raw Bayer mosaic, GBRG.
    BayerGb8,
    /// 8-bit raw Bayer mosaic, BGGR.
    BayerBg8,
}

impl PixelFormat {
    /// Every format the driver converts.
    pub const ALL: [PixelFormat; 8] = [
        PixelFormat::Mono8,
        PixelFormat::Mono16,
        PixelFormat::Rgb8,
        PixelFormat::Bgr8,
        PixelFormat::BayerRg8,
        PixelFormat::BayerGr8,
        PixelFormat::BayerGb8,
        PixelFormat::BayerBg8,
    ];

    /// The PFNC name, as a rig file's `pixel_format` gives it.
    pub fn name(self) -> &'static str {
        match self {
            PixelFormat::Mono8 => "Mono8",
            PixelFormat::Mono16 => "Mono16",
            PixelFormat::Rgb8 => "RGB8",
            PixelFormat::Bgr8 => "BGR8",
            PixelFormat::BayerRg8 => "BayerRG8",
            PixelFormat::BayerGr8 => "BayerGR8",
            PixelFormat::BayerGb8 => "BayerGB8",
            PixelFormat::BayerBg8 => "BayerBG8",
        }
    }

    /// The format of a PFNC name, `None` for one the driver does not convert.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The PFNC code the camera's registers and the stream's buffers carry.
    pub fn aravis(self) -> ::aravis::PixelFormat {
        use ::aravis::PixelFormat as A;
        match self {
            PixelFormat::Mono8 => A::MONO_8,
            PixelFormat::Mono16 => A::MONO_16,
            PixelFormat::Rgb8 => A::RGB_8_PACKED,
            PixelFormat::Bgr8 => A::BGR_8_PACKED,
            PixelFormat::BayerRg8 => A::BAYER_RG_8,
            PixelFormat::BayerGr8 => A::BAYER_GR_8,
            PixelFormat::BayerGb8 => A::BAYER_GB_8,
            PixelFormat::BayerBg8 => A::BAYER_BG_8,
        }
    }

    /// The format of a buffer's PFNC code, `None` for one the driver does not convert.
    pub fn from_aravis(code: ::aravis::PixelFormat) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.aravis() == code)
    }

    /// Bytes per pixel in a packed row.
    fn bytes_per_pixel(self) -> usize {
        match self {
            PixelFormat::Mono16 => 2,
            PixelFormat::Rgb8 | PixelFormat::Bgr8 => 3,
            _ => 1,
        }
    }
}

/// One frame of `format`, `width` × `height` pixels in packed rows at the start of `data`, as
/// a new 8-bit BGR image. OpenCV's Bayer codes name the mosaic by its second row, so GenICam's
/// RGGB is OpenCV's `BayerBG`.
pub fn to_bgr(data: &[u8], width: i32, height: i32, format: PixelFormat) -> Result<Mat, String> {
    let (w, h) = (usize::try_from(width), usize::try_from(height));
    let (Ok(w), Ok(h)) = (w, h) else {
        return Err(format!("a {width} x {height} frame"));
    };
    let need = w * h * format.bytes_per_pixel();
    let Some(data) = data.get(..need).filter(|_| w > 0 && h > 0) else {
        return Err(format!(
            "a {width} x {height} {} frame needs {need} bytes, the buffer holds {}",
            format.name(),
            data.len()
        ));
    };
    let cv = |e: opencv::Error| e.to_string();
    let mut bgr = Mat::default();
    let code = match format {
        PixelFormat::Mono8 => imgproc::COLOR_GRAY2BGR,
        PixelFormat::Rgb8 => imgproc::COLOR_RGB2BGR,
        PixelFormat::BayerRg8 => imgproc::COLOR_BayerBG2BGR,
        PixelFormat::BayerGr8 => imgproc::COLOR_BayerGB2BGR,
        PixelFormat::BayerGb8 => imgproc::COLOR_BayerGR2BGR,
        PixelFormat::BayerBg8 => imgproc::COLOR_BayerRG2BGR,
        PixelFormat::Bgr8 => {
            let view = Mat::new_rows_cols_with_bytes::<Vec3b>(height, width, data).map_err(cv)?;
            view.copy_to(&mut bgr).map_err(cv)?;
            return Ok(bgr);
        }
        PixelFormat::Mono16 => {
            let view = Mat::new_rows_cols_with_bytes::<u16>(height, width, data).map_err(cv)?;
            let mut gray = Mat::default();
            view.convert_to(&mut gray, CV_8U, 1.0 / 256.0, 0.0)
                .map_err(cv)?;
            imgproc::cvt_color_def(&gray, &mut bgr, imgproc::COLOR_GRAY2BGR).map_err(cv)?;
            return Ok(bgr);
        }
    };
    let view = if format == PixelFormat::Rgb8 {
        Mat::new_rows_cols_with_bytes::<Vec3b>(height, width, data)
    } else {
        Mat::new_rows_cols_with_bytes::<u8>(height, width, data)
    }
    .map_err(cv)?;
    imgproc::cvt_color_def(&view, &mut bgr, code).map_err(cv)?;
    Ok(bgr)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bgr_at(m: &Mat, row: i32, col: i32) -> [u8; 3] {
        let v = m.at_2d::<Vec3b>(row, col).unwrap();
        [v[0], v[1], v[2]]
    }

    #[test]
    fn names_and_codes_round_trip() {
        for f in PixelFormat::ALL {
            assert_eq!(PixelFormat::from_name(f.name()), Some(f));
            assert_eq!(PixelFormat::from_aravis(f.aravis()), Some(f));
        }
        assert_eq!(PixelFormat::from_name("Mono12Packed"), None);
        assert_eq!(PixelFormat::Mono8.aravis().raw(), 0x0108_0001);
    }

    #[test]
    fn mono_rgb_and_bgr_bytes_become_the_same_bgr_pixels() {
        let gray = [10u8, 20, 30, 40, 50, 60];
        let m = to_bgr(&gray, 3, 2, PixelFormat::Mono8).unwrap();
        assert_eq!((m.cols(), m.rows(), m.channels()), (3, 2, 3));
        assert_eq!(bgr_at(&m, 1, 2), [60, 60, 60]);
        let mono16: Vec<u8> = gray
            .iter()
            .flat_map(|&g| (u16::from(g) << 8).to_le_bytes())
            .collect();
        let m16 = to_bgr(&mono16, 3, 2, PixelFormat::Mono16).unwrap();
        assert_eq!(bgr_at(&m16, 1, 2), [60, 60, 60]);
        let rgb = [200u8, 100, 50].repeat(4);
        assert_eq!(
            bgr_at(&to_bgr(&rgb, 2, 2, PixelFormat::Rgb8).unwrap(), 1, 1),
            [50, 100, 200]
        );
        let bgr = [50u8, 100, 200].repeat(4);
        assert_eq!(
            bgr_at(&to_bgr(&bgr, 2, 2, PixelFormat::Bgr8).unwrap(), 1, 1),
            [50, 100, 200]
        );
    }

    /// A 4 × 4 mosaic of the colour (r, g, b) in the layout `cfa` (top-left 2 × 2 cell).
    fn mosaic(cfa: [char; 4], (r, g, b): (u8, u8, u8)) -> Vec<u8> {
        let of = |c: char| match c {
            'R' => r,
            'G' => g,
            _ => b,
        };
        (0..16)
            .map(|i| of(cfa[((i / 4) % 2) * 2 + (i % 4) % 2]))
            .collect()
    }

    #[test]
    fn each_bayer_layout_gives_back_the_colour_it_was_laid_with() {
        let layouts = [
            (PixelFormat::BayerRg8, ['R', 'G', 'G', 'B']),
            (PixelFormat::BayerGr8, ['G', 'R', 'B', 'G']),
            (PixelFormat::BayerGb8, ['G', 'B', 'R', 'G']),
            (PixelFormat::BayerBg8, ['B', 'G', 'G', 'R']),
        ];
        for (format, cfa) in layouts {
            let m = to_bgr(&mosaic(cfa, (200, 100, 50)), 4, 4, format).unwrap();
            assert_eq!(bgr_at(&m, 1, 1), [50, 100, 200], "{format:?}");
        }
    }

    #[test]
    fn a_short_buffer_is_an_error_not_a_read_past_its_end() {
        let e = to_bgr(&[0u8; 11], 4, 3, PixelFormat::Mono8).unwrap_err();
        assert!(e.contains("needs 12 bytes, the buffer holds 11"), "{e}");
        assert!(to_bgr(&[0u8; 35], 4, 3, PixelFormat::Rgb8).is_err());
        assert!(to_bgr(&[], 0, 0, PixelFormat::Mono8).is_err());
        assert!(to_bgr(&[0u8; 4], -2, -2, PixelFormat::Mono8).is_err());
    }
}
