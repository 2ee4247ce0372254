//! 8-bit images (grayscale, RGB, RGBA, rows top to bottom) and their PNG files.

use crate::{Error, Result};
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channels {
    Gray,
    Rgb,
    Rgba,
}

impl Channels {
    pub fn count(self) -> usize {
        match self {
            Channels::Gray => 1,
            Channels::Rgb => 3,
            Channels::Rgba => 4,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub channels: Channels,
    /// Row-major, `channels.count()` bytes per pixel.
    pub data: Vec<u8>,
}

impl Image {
    /// A blank image of one colour (its length gives the channel count: 1, 3 or 4).
    pub fn filled(width: usize, height: usize, colour: &[u8]) -> Result<Image> {
        let channels = match colour.len() {
            1 => Channels::Gray,
            3 => Channels::Rgb,
            4 => Channels::Rgba,
            n => return Err(Error::InvalidArgument(format!("a colour has 1, 3 or 4 channels, not {n}"))),
        };
        Ok(Image { width, height, channels, data: colour.repeat(width * height) })
    }

    /// Grayscale from values in [0, 1] (clamped; NaN is black), row-major.
    pub fn from_unit(width: usize, height: usize, values: &[f32]) -> Result<Image> {
        if values.len() != width * height {
            return Err(Error::InvalidArgument(format!("{} values for a {width}x{height} image", values.len())));
        }
        let data = values.iter().map(|&v| (v.clamp(0.0, 1.0) * 255.0).round() as u8).collect();
        Ok(Image { width, height, channels: Channels::Gray, data })
    }

    /// A silhouette (S, S) in [0, 1] as a grayscale image.
    pub fn from_silhouette(alpha: &candle_core::Tensor) -> Result<Image> {
        let (h, w) = alpha.dims2()?;
        Image::from_unit(w, h, &alpha.to_dtype(candle_core::DType::F32)?.flatten_all()?.to_vec1::<f32>()?)
    }

    pub fn to_rgb(&self) -> Image {
        let data = match self.channels {
            Channels::Rgb => self.data.clone(),
            Channels::Gray => self.data.iter().flat_map(|&g| [g, g, g]).collect(),
            // over white, as the previews are shown
            Channels::Rgba => self
                .data
                .chunks_exact(4)
                .flat_map(|p| {
                    let a = p[3] as u32;
                    std::array::from_fn::<u8, 3, _>(|k| ((p[k] as u32 * a + 255 * (255 - a) + 127) / 255) as u8)
                })
                .collect(),
        };
        Image { width: self.width, height: self.height, channels: Channels::Rgb, data }
    }

    pub fn pixel(&self, x: usize, y: usize) -> &[u8] {
        let c = self.channels.count();
        &self.data[(y * self.width + x) * c..(y * self.width + x + 1) * c]
    }

    fn check(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 || self.data.len() != self.width * self.height * self.channels.count() {
            return Err(Error::InvalidArgument(format!(
                "a {}x{} {:?} image cannot hold {} bytes",
                self.width,
                self.height,
                self.channels,
                self.data.len()
            )));
        }
        Ok(())
    }
}

/// Writes an image as an 8-bit PNG.
pub fn write_png(path: &Path, image: &Image) -> Result<()> {
    image.check()?;
    let mut out = crate::files::AtomicFile::create(path)?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(out.file()), image.width as u32, image.height as u32);
    encoder.set_color(match image.channels {
        Channels::Gray => png::ColorType::Grayscale,
        Channels::Rgb => png::ColorType::Rgb,
        Channels::Rgba => png::ColorType::Rgba,
    });
    encoder.set_depth(png::BitDepth::Eight);
    let written = encoder.write_header().and_then(|mut writer| {
        writer.write_image_data(&image.data)?;
        writer.finish()
    });
    let io = |e: png::EncodingError| match e {
        png::EncodingError::IoError(io) => io,
        other => std::io::Error::other(other.to_string()),
    };
    written.map_err(|e| out.error(&io(e)))?;
    out.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_png(path: &Path) -> (png::OutputInfo, Vec<u8>) {
        let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        buf.truncate(info.buffer_size());
        (info, buf)
    }

    #[test]
    fn png_round_trip_for_every_channel_layout() {
        let dir = std::env::temp_dir().join(format!("mh_png_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (colour, kind) in [
            (&[7u8][..], png::ColorType::Grayscale),
            (&[1, 2, 3], png::ColorType::Rgb),
            (&[1, 2, 3, 4], png::ColorType::Rgba),
        ] {
            let mut img = Image::filled(5, 3, colour).unwrap();
            let last = img.data.len() - 1;
            img.data[last] = 200;
            let path = dir.join(format!("{kind:?}.png"));
            write_png(&path, &img).unwrap();
            let (info, data) = read_png(&path);
            assert_eq!((info.width, info.height, info.color_type), (5, 3, kind));
            assert_eq!(data, img.data);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_images_and_paths_are_errors() {
        let mut img = Image::filled(2, 2, &[0, 0, 0]).unwrap();
        img.data.pop();
        assert!(matches!(write_png(Path::new("/tmp/never.png"), &img), Err(Error::InvalidArgument(_))));
        let ok = Image::filled(2, 2, &[0]).unwrap();
        assert!(matches!(write_png(Path::new("/nonexistent/dir/x.png"), &ok), Err(Error::Write { .. })));
        assert!(Image::filled(2, 2, &[0, 0]).is_err());
        assert!(Image::from_unit(2, 2, &[0.0; 3]).is_err());
    }

    #[test]
    fn unit_values_map_to_bytes_and_rgba_composes_over_white() {
        let img = Image::from_unit(3, 1, &[0.0, 0.5, f32::NAN]).unwrap();
        assert_eq!(img.data, vec![0, 128, 0]);
        let rgba = Image { width: 1, height: 1, channels: Channels::Rgba, data: vec![0, 0, 0, 0] };
        assert_eq!(rgba.to_rgb().data, vec![255, 255, 255]);
    }
}
