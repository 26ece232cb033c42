//! Checked views of borrowed image bytes, as `sensor_msgs/msg/Image` carries them.

use crate::VisionError;

/// How a colour image stores its pixels (ROS `image_encodings` names).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColorEncoding {
    /// `rgb8`: red, green, blue bytes.
    Rgb8,
    /// `bgr8`: blue, green, red bytes.
    Bgr8,
    /// `rgba8`: red, green, blue, alpha bytes.
    Rgba8,
    /// `bgra8`: blue, green, red, alpha bytes.
    Bgra8,
}

impl ColorEncoding {
    /// The encoding of a ROS encoding name; `None` for anything else.
    pub fn from_ros(name: &str) -> Option<ColorEncoding> {
        match name {
            "rgb8" => Some(ColorEncoding::Rgb8),
            "bgr8" => Some(ColorEncoding::Bgr8),
            "rgba8" => Some(ColorEncoding::Rgba8),
            "bgra8" => Some(ColorEncoding::Bgra8),
            _ => None,
        }
    }

    /// Bytes per pixel.
    pub fn bytes_per_pixel(self) -> usize {
        match self {
            ColorEncoding::Rgb8 | ColorEncoding::Bgr8 => 3,
            ColorEncoding::Rgba8 | ColorEncoding::Bgra8 => 4,
        }
    }

    /// Byte offsets of red, green and blue within a pixel.
    pub fn offsets(self) -> [usize; 3] {
        match self {
            ColorEncoding::Rgb8 | ColorEncoding::Rgba8 => [0, 1, 2],
            ColorEncoding::Bgr8 | ColorEncoding::Bgra8 => [2, 1, 0],
        }
    }
}

/// How a depth image stores its pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DepthEncoding {
    /// `16UC1` (or `mono16`): unsigned millimetres, 0 = no return.
    Millimetres16,
    /// `32FC1`: float metres; 0, negative or not finite = no return.
    Metres32,
}

impl DepthEncoding {
    /// The encoding of a ROS encoding name; `None` for anything else.
    pub fn from_ros(name: &str) -> Option<DepthEncoding> {
        match name {
            "16UC1" | "mono16" => Some(DepthEncoding::Millimetres16),
            "32FC1" => Some(DepthEncoding::Metres32),
            _ => None,
        }
    }

    /// Bytes per pixel.
    pub fn bytes_per_pixel(self) -> usize {
        match self {
            DepthEncoding::Millimetres16 => 2,
            DepthEncoding::Metres32 => 4,
        }
    }
}

/// The checks every image view shares: a non-empty size and `step × height` bytes.
fn check(
    data: &[u8],
    width: u32,
    height: u32,
    step: usize,
    bytes_per_pixel: usize,
) -> Result<(), VisionError> {
    if width == 0 || height == 0 || data.is_empty() {
        return Err(VisionError::Empty {
            width,
            height,
            bytes: data.len(),
        });
    }
    let row = width as usize * bytes_per_pixel;
    let want = step as u64 * u64::from(height);
    if step < row || data.len() as u64 != want {
        return Err(VisionError::SizeMismatch {
            width,
            height,
            bytes_per_pixel,
            step,
            bytes: data.len(),
            row,
            want,
        });
    }
    Ok(())
}

/// A colour image over borrowed bytes, size checked.
#[derive(Debug, Clone, Copy)]
pub struct ColorImage<'a> {
    data: &'a [u8],
    width: u32,
    height: u32,
    step: usize,
    encoding: ColorEncoding,
}

impl<'a> ColorImage<'a> {
    /// A view of `data`: `height` rows of `step` bytes, each starting with `width` pixels.
    pub fn new(
        data: &'a [u8],
        width: u32,
        height: u32,
        step: usize,
        encoding: ColorEncoding,
    ) -> Result<Self, VisionError> {
        check(data, width, height, step, encoding.bytes_per_pixel())?;
        Ok(ColorImage {
            data,
            width,
            height,
            step,
            encoding,
        })
    }

    /// A view from ROS `sensor_msgs/Image` fields.
    pub fn from_ros(
        data: &'a [u8],
        width: u32,
        height: u32,
        step: u32,
        encoding: &str,
    ) -> Result<Self, VisionError> {
        let enc = ColorEncoding::from_ros(encoding)
            .ok_or_else(|| VisionError::UnknownEncoding(encoding.to_owned()))?;
        ColorImage::new(data, width, height, step as usize, enc)
    }

    /// Width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The encoding.
    pub fn encoding(&self) -> ColorEncoding {
        self.encoding
    }

    /// The pixel bytes of row `y` (`width × bytes_per_pixel` bytes).
    pub fn row(&self, y: usize) -> &'a [u8] {
        let start = y * self.step;
        &self.data[start..start + self.width as usize * self.encoding.bytes_per_pixel()]
    }
}

/// A depth image over borrowed bytes, size checked.
#[derive(Debug, Clone, Copy)]
pub struct DepthImage<'a> {
    data: &'a [u8],
    width: u32,
    height: u32,
    step: usize,
    encoding: DepthEncoding,
    big_endian: bool,
}

impl<'a> DepthImage<'a> {
    /// A view of `data`: `height` rows of `step` bytes; `big_endian` as ROS `is_bigendian`.
    pub fn new(
        data: &'a [u8],
        width: u32,
        height: u32,
        step: usize,
        encoding: DepthEncoding,
        big_endian: bool,
    ) -> Result<Self, VisionError> {
        check(data, width, height, step, encoding.bytes_per_pixel())?;
        Ok(DepthImage {
            data,
            width,
            height,
            step,
            encoding,
            big_endian,
        })
    }

    /// A view from ROS `sensor_msgs/Image` fields.
    pub fn from_ros(
        data: &'a [u8],
        width: u32,
        height: u32,
        step: u32,
        encoding: &str,
        is_bigendian: u8,
    ) -> Result<Self, VisionError> {
        let enc = DepthEncoding::from_ros(encoding)
            .ok_or_else(|| VisionError::UnknownEncoding(encoding.to_owned()))?;
        DepthImage::new(data, width, height, step as usize, enc, is_bigendian != 0)
    }

    /// Width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The depth at pixel `(x, y)`, m; `None` for no return.
    #[inline]
    pub fn depth_m(&self, x: usize, y: usize) -> Option<f32> {
        let bpp = self.encoding.bytes_per_pixel();
        let i = y * self.step + x * bpp;
        let b = &self.data[i..i + bpp];
        let m = match self.encoding {
            DepthEncoding::Millimetres16 => {
                let raw = [b[0], b[1]];
                let mm = if self.big_endian {
                    u16::from_be_bytes(raw)
                } else {
                    u16::from_le_bytes(raw)
                };
                f32::from(mm) / 1000.0
            }
            DepthEncoding::Metres32 => {
                let raw = [b[0], b[1], b[2], b[3]];
                if self.big_endian {
                    f32::from_be_bytes(raw)
                } else {
                    f32::from_le_bytes(raw)
                }
            }
        };
        (m.is_finite() && m > 0.0).then_some(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_checked() {
        let data = vec![0u8; 4 * 3 * 2];
        assert!(ColorImage::from_ros(&data, 4, 2, 12, "rgb8").is_ok());
        assert!(matches!(
            ColorImage::from_ros(&data, 4, 2, 11, "rgb8"),
            Err(VisionError::SizeMismatch { .. })
        ));
        assert!(matches!(
            ColorImage::from_ros(&data, 5, 2, 12, "rgb8"),
            Err(VisionError::SizeMismatch { .. })
        ));
        assert!(matches!(
            ColorImage::from_ros(&data[..20], 4, 2, 12, "rgb8"),
            Err(VisionError::SizeMismatch { .. })
        ));
        assert!(matches!(
            ColorImage::from_ros(&data, 0, 2, 12, "rgb8"),
            Err(VisionError::Empty { .. })
        ));
        assert!(matches!(
            ColorImage::from_ros(&[], 4, 2, 12, "rgb8"),
            Err(VisionError::Empty { .. })
        ));
        assert_eq!(
            ColorImage::from_ros(&data, 4, 2, 12, "yuv422").err(),
            Some(VisionError::UnknownEncoding("yuv422".into()))
        );
        // A huge declared size does not overflow.
        assert!(ColorImage::from_ros(&data, u32::MAX, u32::MAX, u32::MAX, "rgb8").is_err());
        // Padding at the end of each row is allowed.
        let padded = vec![0u8; 16 * 2];
        assert!(ColorImage::from_ros(&padded, 4, 2, 16, "rgb8").is_ok());
    }

    #[test]
    fn depth_encodings_read_metres() {
        let mm: Vec<u8> = [1500u16, 0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let d = DepthImage::from_ros(&mm, 2, 1, 4, "16UC1", 0).expect("valid");
        assert_eq!(d.depth_m(0, 0), Some(1.5));
        assert_eq!(d.depth_m(1, 0), None);
        let be: Vec<u8> = [1500u16].iter().flat_map(|v| v.to_be_bytes()).collect();
        let d = DepthImage::from_ros(&be, 1, 1, 2, "16UC1", 1).expect("valid");
        assert_eq!(d.depth_m(0, 0), Some(1.5));
        let m: Vec<u8> = [2.25f32, f32::NAN, -1.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let d = DepthImage::from_ros(&m, 3, 1, 12, "32FC1", 0).expect("valid");
        assert_eq!(d.depth_m(0, 0), Some(2.25));
        assert_eq!(d.depth_m(1, 0), None);
        assert_eq!(d.depth_m(2, 0), None);
        assert!(DepthImage::from_ros(&m, 3, 1, 12, "64FC1", 0).is_err());
    }
}
