//! PGM/PPM images (P2, P5 8- and 16-bit, P3, P6), decoded to samples top row first;
//! every fault says what the file holds and what was expected.

use std::path::Path;

use super::MapError;

/// A decoded PGM/PPM image: samples top row first, `channels` per pixel.
pub(super) struct Pnm {
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) channels: u8,
    pub(super) maxval: u16,
    pub(super) samples: Vec<u16>,
}

/// An image fault, before the file name is attached.
#[derive(Debug)]
pub(super) enum PnmError {
    Unsupported(&'static str),
    BadMagic(String),
    Malformed(String),
    Truncated {
        expected: u64,
        found: u64,
        unit: &'static str,
    },
    SizeMismatch {
        width: u32,
        height: u32,
        expected: u64,
        found: u64,
        unit: &'static str,
    },
}

const BYTES: &str = "bytes of pixels";
const VALUES: &str = "pixel values";

impl PnmError {
    pub(super) fn at(self, image: &Path) -> MapError {
        let image = image.to_path_buf();
        match self {
            Self::Unsupported(format) => MapError::UnsupportedImage { image, format },
            Self::BadMagic(found) => MapError::BadMagic { image, found },
            Self::Malformed(message) => MapError::MalformedImage { image, message },
            Self::Truncated {
                expected,
                found,
                unit,
            } => MapError::Truncated {
                image,
                expected,
                found,
                unit,
            },
            Self::SizeMismatch {
                width,
                height,
                expected,
                found,
                unit,
            } => MapError::SizeMismatch {
                image,
                width,
                height,
                expected,
                found,
                unit,
            },
        }
    }
}

impl Pnm {
    pub(super) fn parse(bytes: &[u8]) -> Result<Self, PnmError> {
        let (channels, binary) = match bytes.get(..2) {
            Some(b"P5") => (1u8, true),
            Some(b"P2") => (1, false),
            Some(b"P6") => (3, true),
            Some(b"P3") => (3, false),
            _ => return Err(identify(bytes)),
        };
        let mut cur = Cursor { bytes, pos: 2 };
        let width = cur.header_number("width")?;
        let height = cur.header_number("height")?;
        let maxval = cur.header_number("maxval")?;
        if width == 0 || height == 0 {
            return Err(PnmError::Malformed(format!(
                "size {width}×{height} has no pixels"
            )));
        }
        let maxval = u16::try_from(maxval)
            .ok()
            .filter(|&m| m > 0)
            .ok_or_else(|| PnmError::Malformed(format!("maxval {maxval} is outside 1..=65535")))?;
        let count = (width as u64)
            .checked_mul(height as u64)
            .and_then(|n| n.checked_mul(channels as u64))
            .filter(|&n| n <= isize::MAX as u64 / 2)
            .ok_or_else(|| PnmError::Malformed(format!("size {width}×{height} is too large")))?;
        let size = (width, height);
        let samples = if binary {
            cur.binary_samples(size, count, maxval, width as u64 * channels as u64)?
        } else {
            cur.ascii_samples(size, count, maxval)?
        };
        Ok(Self {
            width,
            height,
            channels,
            maxval,
            samples,
        })
    }
}

/// Why a file that is not PGM/PPM was refused.
fn identify(bytes: &[u8]) -> PnmError {
    const FORMATS: [(&[u8], &str); 9] = [
        (b"\x89PNG", "PNG"),
        (b"\xff\xd8", "JPEG"),
        (b"BM", "BMP"),
        (b"GIF8", "GIF"),
        (b"II*\0", "TIFF"),
        (b"MM\0*", "TIFF"),
        (b"P1", "PBM bitmap (P1)"),
        (b"P4", "PBM bitmap (P4)"),
        (b"P7", "PAM (P7)"),
    ];
    if let Some((_, name)) = FORMATS.iter().find(|(magic, _)| bytes.starts_with(magic)) {
        return PnmError::Unsupported(name);
    }
    if bytes.is_empty() {
        return PnmError::BadMagic("nothing (the file is empty)".into());
    }
    let head = &bytes[..bytes.len().min(8)];
    PnmError::BadMagic(format!("\"{}\"", head.escape_ascii()))
}

/// A read position in a PGM/PPM file.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Cursor<'_> {
    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.pos).copied()
    }

    /// Skips whitespace and `#` comments (to the end of their line).
    fn skip_blanks(&mut self) {
        while let Some(b) = self.peek() {
            if b == b'#' {
                while self.peek().is_some_and(|b| b != b'\n' && b != b'\r') {
                    self.pos += 1;
                }
            } else if b.is_ascii_whitespace() {
                self.pos += 1;
            } else {
                break;
            }
        }
    }

    /// A decimal number at the cursor (saturating at u32::MAX), if one is there.
    fn digits(&mut self) -> Option<u32> {
        let start = self.pos;
        let mut n = 0u32;
        while let Some(d) = self.peek().filter(u8::is_ascii_digit) {
            n = n.saturating_mul(10).saturating_add((d - b'0') as u32);
            self.pos += 1;
        }
        (self.pos > start).then_some(n)
    }

    /// What is at the cursor, for messages.
    fn here(&self) -> String {
        match self.bytes.get(self.pos..) {
            Some(rest) if !rest.is_empty() => {
                format!("\"{}\"", rest[..rest.len().min(8)].escape_ascii())
            }
            _ => "the end of the file".into(),
        }
    }

    fn header_number(&mut self, what: &str) -> Result<u32, PnmError> {
        self.skip_blanks();
        let n = self.digits().ok_or_else(|| {
            PnmError::Malformed(format!(
                "expected the {what} (a decimal number) in the header, found {}",
                self.here()
            ))
        })?;
        match self.peek() {
            None | Some(b'#') => Ok(n),
            Some(b) if b.is_ascii_whitespace() => Ok(n),
            Some(_) => Err(PnmError::Malformed(format!(
                "the {what} {n} is followed by {}",
                self.here()
            ))),
        }
    }

    /// The raster of a binary file: one whitespace byte after maxval, then 1 byte per
    /// sample (maxval < 256) or 2 bytes big-endian. A little trailing whitespace (less
    /// than one row, as some writers add a newline) is allowed.
    fn binary_samples(
        &mut self,
        size: (u32, u32),
        count: u64,
        maxval: u16,
        row: u64,
    ) -> Result<Vec<u16>, PnmError> {
        let wide = maxval > 255;
        let need = count * if wide { 2 } else { 1 };
        match self.peek() {
            Some(b'#') => {
                return Err(PnmError::Malformed(
                    "a comment follows the maxval; the raster must start after one whitespace byte"
                        .into(),
                ))
            }
            Some(_) => self.pos += 1,
            None => {}
        }
        let mut rest = &self.bytes[self.pos..];
        // Windows line ending after maxval: skip its '\n' when it is one byte too many.
        if self.bytes[self.pos - 1] == b'\r' && rest.len() as u64 == need + 1 && rest[0] == b'\n' {
            rest = &rest[1..];
        }
        let found = rest.len() as u64;
        if found < need {
            return Err(PnmError::Truncated {
                expected: need,
                found,
                unit: BYTES,
            });
        }
        let (raster, extra) = rest.split_at(need as usize);
        let row_bytes = row * if wide { 2 } else { 1 };
        if !(extra.iter().all(u8::is_ascii_whitespace) && (extra.len() as u64) < row_bytes) {
            let (width, height) = size;
            return Err(PnmError::SizeMismatch {
                width,
                height,
                expected: need,
                found,
                unit: BYTES,
            });
        }
        let samples: Vec<u16> = if wide {
            raster
                .chunks_exact(2)
                .map(|b| u16::from_be_bytes([b[0], b[1]]))
                .collect()
        } else {
            raster.iter().map(|&b| b as u16).collect()
        };
        check_samples(&samples, maxval)?;
        Ok(samples)
    }

    /// The raster of an ASCII file: decimal samples separated by whitespace (comments
    /// are skipped too).
    fn ascii_samples(
        &mut self,
        size: (u32, u32),
        count: u64,
        maxval: u16,
    ) -> Result<Vec<u16>, PnmError> {
        let left = self.bytes.len() - self.pos;
        let mut samples = Vec::with_capacity((count as usize).min(left / 2 + 1));
        while (samples.len() as u64) < count {
            self.skip_blanks();
            if self.peek().is_none() {
                return Err(PnmError::Truncated {
                    expected: count,
                    found: samples.len() as u64,
                    unit: VALUES,
                });
            }
            let v = self.sample()?;
            if v > maxval as u32 {
                return Err(PnmError::Malformed(format!(
                    "pixel value {v} exceeds maxval {maxval}"
                )));
            }
            samples.push(v as u16);
        }
        let mut extra = 0u64;
        loop {
            self.skip_blanks();
            if self.peek().is_none() {
                break;
            }
            self.sample()?;
            extra += 1;
        }
        if extra > 0 {
            let (width, height) = size;
            return Err(PnmError::SizeMismatch {
                width,
                height,
                expected: count,
                found: count + extra,
                unit: VALUES,
            });
        }
        Ok(samples)
    }

    /// One ASCII sample, ending at whitespace, a comment or the end.
    fn sample(&mut self) -> Result<u32, PnmError> {
        let v = self.digits();
        match (v, self.peek()) {
            (Some(v), None) => Ok(v),
            (Some(v), Some(b)) if b.is_ascii_whitespace() || b == b'#' => Ok(v),
            _ => Err(PnmError::Malformed(format!(
                "expected a pixel value (a decimal number), found {}",
                self.here()
            ))),
        }
    }
}

fn check_samples(samples: &[u16], maxval: u16) -> Result<(), PnmError> {
    match samples.iter().find(|&&s| s > maxval) {
        Some(s) => Err(PnmError::Malformed(format!(
            "pixel value {s} exceeds maxval {maxval}"
        ))),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::*;
    use super::super::{FREE, OCCUPIED, UNKNOWN};

    #[test]
    fn p2_with_comments_is_read_and_flipped() {
        let img = "P2\n# made by hand\n3 # width\n# height next\n2\n255 # maxval\n0 254 205\n# a comment in the raster\n254 254 0\n";
        let map = load_with("p2", img.as_bytes(), &[]).unwrap();
        assert_eq!((map.width(), map.height()), (3, 2));
        assert_eq!(
            image_order(&map),
            [OCCUPIED, FREE, UNKNOWN, FREE, FREE, OCCUPIED]
        );
        // Row 0 is the bottom row of the image.
        assert_eq!(map.value(2, 0), OCCUPIED);
        assert_eq!(map.value(0, 1), OCCUPIED);
        assert_eq!(map.value(3, 0), UNKNOWN);
        assert!(map.is_occupied(0, 1) && !map.is_occupied(1, 1));
        assert!((map.occupied_fraction() - 2.0 / 6.0).abs() < 1e-12);
        assert!((map.unknown_fraction() - 1.0 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn p6_and_p3_named_pgm_are_read_as_grey() {
        let px: [[u8; 3]; 5] = [
            [255, 255, 255],
            [0, 0, 0],
            [205, 205, 205],
            [255, 0, 0],
            [0, 255, 255],
        ];
        let mut p6 = b"P6\n5 1\n255\n".to_vec();
        p6.extend(px.iter().flatten());
        // Means 255, 0, 205, 85 (p 0.667 > 0.65), 170 (p 0.333).
        let want = [FREE, OCCUPIED, UNKNOWN, OCCUPIED, UNKNOWN];
        assert_eq!(load_with("p6", &p6, &[]).unwrap().data(), want);
        let p3 = format!(
            "P3 5 1 255\n{}\n",
            px.iter()
                .flatten()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(" ")
        );
        assert_eq!(load_with("p3", p3.as_bytes(), &[]).unwrap().data(), want);
    }

    #[test]
    fn sixteen_bit_p5_is_big_endian() {
        let mut img = b"P5\n4 1\n65535\n".to_vec();
        for v in [0u16, 65535, 205 * 257, 65279] {
            img.extend(v.to_be_bytes());
        }
        let map = load_with("p5-16", &img, &[]).unwrap();
        assert_eq!(map.data(), [OCCUPIED, FREE, UNKNOWN, FREE]);
        // A small maxval scales too: 3 of 15 is p = 0.8.
        assert_eq!(
            load_with("p5-15", b"P5 2 1 15\n\x03\x0f", &[])
                .unwrap()
                .data(),
            [OCCUPIED, FREE]
        );
    }

    #[test]
    fn bad_images_are_refused() {
        let cases: &[(&[u8], &str)] = &[
            (
                b"P5\n4 4\n255\n0123456789",
                "truncated image: expected 16 bytes of pixels, found 10",
            ),
            (
                b"P5\n4 4\n65535\n0123456789",
                "expected 32 bytes of pixels, found 10",
            ),
            (
                b"P5\n3 2\n255\n\0\0\0\0\0\0\0\0",
                "header says 3×2 pixels, which need 6 bytes of pixels, but the file holds 8",
            ),
            (b"P2\n2 2\n255\n0 0 0\n", "expected 4 pixel values, found 3"),
            (
                b"P2\n2 1\n255\n0 0 0\n",
                "header says 2×1 pixels, which need 2 pixel values, but the file holds 3",
            ),
            (
                b"P2\n2 1\n255\n0 300\n",
                "pixel value 300 exceeds maxval 255",
            ),
            (b"P2\n2 1\n255\n0 x\n", "expected a pixel value"),
            (b"P5\n2 1\n15\n\x00\x10", "pixel value 16 exceeds maxval 15"),
            (b"P5\n0 1\n255\n", "size 0×1 has no pixels"),
            (b"P5\n1 1\n0\n\0", "maxval 0 is outside"),
            (b"P5\n1 1\n70000\n\0", "maxval 70000 is outside"),
            (b"P5\n1x 1\n255\n\0", "the width 1 is followed by"),
            (
                b"P5\n1\n",
                "expected the height (a decimal number) in the header, found the end of the file",
            ),
            (
                b"P5\n4294967295 4294967295\n255\n\0",
                "size 4294967295×4294967295 is too large",
            ),
            (
                b"P5\n70000 70000\n255\n\0",
                "expected 4900000000 bytes of pixels, found 1",
            ),
            (b"\x89PNG\r\n\x1a\n", "PNG images are not supported"),
            (b"P4\n1 1\n\0", "PBM bitmap (P4) images are not supported"),
            (
                b"hello world",
                "not a PGM/PPM image: starts with \"hello wo\"",
            ),
            (b"", "the file is empty"),
        ];
        for (i, (img, want)) in cases.iter().enumerate() {
            let (_, m) = message(load_with(&format!("img{i}"), img, &[]));
            assert!(
                m.contains(want),
                "{:?}: {m:?} lacks {want:?}",
                img.escape_ascii().to_string()
            );
            assert!(m.contains("map.pgm"), "{m:?} does not name the image");
        }
    }

    #[test]
    fn trailing_newline_and_crlf_are_tolerated() {
        let mut img = p5(2, 1, &[0, 254]);
        img.push(b'\n');
        assert_eq!(
            load_with("trail", &img, &[]).unwrap().data(),
            [OCCUPIED, FREE]
        );
        assert_eq!(
            load_with("crlf", b"P5\r\n2 1\r\n255\r\n\x00\xfe", &[])
                .unwrap()
                .data(),
            [OCCUPIED, FREE]
        );
    }
}
