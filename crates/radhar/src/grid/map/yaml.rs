//! The map YAML, read as ROS map_server reads it: the image it names, the resolution,
//! the origin, and how pixel shades become cell values.

use std::path::{Path, PathBuf};

use serde_yaml_ng::Value;

use super::image::Pnm;
use super::{MapError, MapMode, FREE, OCCUPIED, UNKNOWN};
use crate::geometry::Pose2;

/// What a map YAML says.
pub(super) struct MapYaml {
    pub(super) image: PathBuf,
    pub(super) resolution: f64,
    pub(super) origin: Pose2,
    pub(super) reading: Reading,
}

/// How pixel shades become cell values.
pub(super) struct Reading {
    pub(super) mode: MapMode,
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
}

impl MapYaml {
    pub(super) fn parse(yaml: &Path, text: &str) -> Result<Self, MapError> {
        let doc = YamlDoc::parse(yaml, text)?;
        let image = doc.image()?;
        let resolution = doc.number("resolution")?;
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(MapError::BadResolution {
                yaml: doc.path(),
                line: doc.line("resolution"),
                value: resolution,
            });
        }
        let origin = doc.origin()?;
        let negate = doc.negate()?;
        let occupied_thresh = doc.threshold("occupied_thresh")?;
        let free_thresh = doc.threshold("free_thresh")?;
        if free_thresh >= occupied_thresh {
            return Err(MapError::ThresholdOrder {
                yaml: doc.path(),
                free: free_thresh,
                occupied: occupied_thresh,
            });
        }
        let mode = doc.mode()?;
        Ok(Self {
            image,
            resolution,
            origin,
            reading: Reading {
                mode,
                negate,
                occupied_thresh,
                free_thresh,
            },
        })
    }
}

/// A parsed YAML mapping, with its text kept to point at the lines of keys.
struct YamlDoc<'a> {
    yaml: &'a Path,
    text: &'a str,
    keys: serde_yaml_ng::Mapping,
}

impl<'a> YamlDoc<'a> {
    fn parse(yaml: &'a Path, text: &'a str) -> Result<Self, MapError> {
        let malformed = |line, column, message| MapError::YamlMalformed {
            yaml: yaml.to_path_buf(),
            line,
            column,
            message,
        };
        if let Some((line, column)) = crate::limits::check_yaml_depth(text) {
            return Err(malformed(
                Some(line),
                Some(column),
                format!(
                    "nested deeper than {} levels (the limit of the YAML readers)",
                    crate::limits::MAX_YAML_DEPTH
                ),
            ));
        }
        if let Some((line, column)) = crate::limits::find_yaml_alias(text) {
            return Err(malformed(
                Some(line),
                Some(column),
                "an alias (`*name`): a map's YAML is a few plain keys, and aliases are \
                 refused (expanded, a few of them can hold gigabytes)"
                    .into(),
            ));
        }
        match serde_yaml_ng::from_str::<Value>(text) {
            Ok(Value::Mapping(keys)) => Ok(Self { yaml, text, keys }),
            Ok(Value::Null) => Err(malformed(
                None,
                None,
                "the document is empty; give keys such as `image: map.pgm`".into(),
            )),
            Ok(other) => Err(malformed(
                None,
                None,
                format!(
                    "the document is {}, not a mapping of keys such as `image:`",
                    describe(&other)
                ),
            )),
            Err(e) => {
                let loc = e.location();
                Err(malformed(
                    loc.as_ref().map(|l| l.line()),
                    loc.map(|l| l.column()),
                    e.to_string(),
                ))
            }
        }
    }

    fn path(&self) -> PathBuf {
        self.yaml.to_path_buf()
    }

    /// Line (1-based) of a top-level `key:` in the text, for messages.
    fn line(&self, key: &str) -> Option<usize> {
        let quoted = [key.to_string(), format!("\"{key}\""), format!("'{key}'")];
        self.text
            .lines()
            .position(|l| {
                quoted.iter().any(|q| {
                    l.strip_prefix(q.as_str())
                        .is_some_and(|r| r.trim_start().starts_with(':'))
                })
            })
            .map(|n| n + 1)
    }

    fn get(&self, key: &'static str) -> Result<&Value, MapError> {
        self.keys.get(key).ok_or_else(|| MapError::MissingKey {
            yaml: self.path(),
            key,
            example: example(key),
        })
    }

    fn wrong_type(&self, key: &'static str, expected: &'static str, found: &Value) -> MapError {
        MapError::WrongType {
            yaml: self.path(),
            key,
            line: self.line(key),
            expected,
            found: describe(found),
        }
    }

    fn number(&self, key: &'static str) -> Result<f64, MapError> {
        let v = self.get(key)?;
        v.as_f64()
            .ok_or_else(|| self.wrong_type(key, "a number", v))
    }

    /// The image path, taken from the YAML's folder unless absolute.
    fn image(&self) -> Result<PathBuf, MapError> {
        let v = self.get("image")?;
        match v.as_str() {
            Some(s) if !s.is_empty() => {
                let folder = self.yaml.parent().unwrap_or(Path::new(""));
                Ok(folder.join(s))
            }
            _ => Err(self.wrong_type("image", "a file name such as map.pgm", v)),
        }
    }

    fn origin(&self) -> Result<Pose2, MapError> {
        let v = self.get("origin")?;
        let xs: Option<Vec<f64>> = v
            .as_sequence()
            .map(|s| s.iter().map(Value::as_f64).collect())
            .unwrap_or(None);
        match xs.as_deref() {
            Some(&[x, y, yaw]) if [x, y, yaw].iter().all(|c| c.is_finite()) => {
                Ok(Pose2::new(x, y, yaw))
            }
            _ => Err(MapError::BadOrigin {
                yaml: self.path(),
                line: self.line("origin"),
                found: describe(v),
            }),
        }
    }

    /// `negate`: an integer (non-zero is true, as map_server reads it) or a boolean,
    /// including YAML 1.1's yes/no/on/off that map_server's yaml-cpp accepts.
    fn negate(&self) -> Result<bool, MapError> {
        let v = self.get("negate")?;
        let b = match v {
            Value::Bool(b) => Some(*b),
            Value::Number(n) => n.as_i64().map(|i| i != 0),
            Value::String(s) => match s.as_str() {
                "y" | "Y" | "yes" | "Yes" | "YES" | "on" | "On" | "ON" | "True" | "TRUE" => {
                    Some(true)
                }
                "n" | "N" | "no" | "No" | "NO" | "off" | "Off" | "OFF" | "False" | "FALSE" => {
                    Some(false)
                }
                _ => None,
            },
            _ => None,
        };
        b.ok_or_else(|| self.wrong_type("negate", "0, 1, true or false", v))
    }

    fn threshold(&self, key: &'static str) -> Result<f64, MapError> {
        let value = self.number(key)?;
        if (0.0..=1.0).contains(&value) {
            Ok(value)
        } else {
            Err(MapError::BadThreshold {
                yaml: self.path(),
                line: self.line(key),
                key,
                value,
                example: example(key),
            })
        }
    }

    fn mode(&self) -> Result<MapMode, MapError> {
        let Some(v) = self.keys.get("mode") else {
            return Ok(MapMode::Trinary);
        };
        let s = v
            .as_str()
            .ok_or_else(|| self.wrong_type("mode", "trinary, scale or raw", v))?;
        MapMode::parse(s).ok_or_else(|| MapError::UnknownMode {
            yaml: self.path(),
            line: self.line("mode"),
            mode: s.to_string(),
        })
    }
}

/// A typical value of a key, for messages.
fn example(key: &str) -> &'static str {
    match key {
        "image" => "map.pgm",
        "resolution" => "0.05",
        "origin" => "[0.0, 0.0, 0.0]",
        "negate" => "0",
        "occupied_thresh" => "0.65",
        "free_thresh" => "0.196",
        _ => "…",
    }
}

/// A YAML value in words, for messages.
fn describe(v: &Value) -> String {
    match v {
        Value::Null => "nothing".into(),
        Value::Sequence(_) => format!("the list {}", clip(&inline(v))),
        Value::Mapping(_) => format!("the mapping {}", clip(&inline(v))),
        Value::String(s) => format!("the string {:?}", clip(s)),
        _ => format!("`{}`", clip(&inline(v))),
    }
}

/// At most 60 characters of `s`: a file that is not a map (a whole text read as one
/// string) is named, not echoed.
fn clip(s: &str) -> String {
    const MAX: usize = 60;
    match s.char_indices().nth(MAX) {
        None => s.to_string(),
        Some((end, _)) => format!("{}… ({} characters)", &s[..end], s.chars().count()),
    }
}

/// A YAML value written inline, as in flow style.
fn inline(v: &Value) -> String {
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n.to_string(),
        Value::String(s) => format!("{s:?}"),
        Value::Sequence(s) => format!("[{}]", s.iter().map(inline).collect::<Vec<_>>().join(", ")),
        Value::Mapping(m) => {
            let kv: Vec<String> = m
                .iter()
                .map(|(k, v)| format!("{}: {}", inline(k), inline(v)))
                .collect();
            format!("{{{}}}", kv.join(", "))
        }
        Value::Tagged(t) => format!("{} {}", t.tag, inline(&t.value)),
    }
}

impl Reading {
    /// Cell values of an image, flipped so that row 0 is the bottom row.
    pub(super) fn cells(&self, image: &Pnm) -> Vec<i8> {
        let (w, ch) = (image.width as usize, image.channels as usize);
        let mut data = Vec::with_capacity(image.samples.len() / ch);
        for row in image.samples.chunks_exact(w * ch).rev() {
            data.extend(row.chunks_exact(ch).map(|px| self.cell(px, image.maxval)));
        }
        data
    }

    /// The value of one pixel, as map_server computes it: the shade is the mean of the
    /// channels; p = (maxval − shade)/maxval, or shade/maxval when negated.
    fn cell(&self, pixel: &[u16], maxval: u16) -> i8 {
        let max = maxval as f64;
        let shade = pixel.iter().map(|&s| s as u32).sum::<u32>() as f64 / pixel.len() as f64;
        if self.mode == MapMode::Raw {
            // nav2 map_io: the 8-bit value itself when a valid occupancy, else unknown.
            let v = (shade * 255.0 / max).round();
            return if (0.0..=100.0).contains(&v) {
                v as i8
            } else {
                UNKNOWN
            };
        }
        let p = if self.negate {
            shade / max
        } else {
            (max - shade) / max
        };
        if p > self.occupied_thresh {
            OCCUPIED
        } else if p < self.free_thresh {
            FREE
        } else if self.mode == MapMode::Trinary {
            UNKNOWN
        } else {
            let ratio = (p - self.free_thresh) / (self.occupied_thresh - self.free_thresh);
            (100.0 * ratio).round_ties_even() as i8
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::*;
    use super::super::OccupancyMap;
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn negate_inverts_the_shades() {
        let img = p5(3, 1, &[0, 254, 205]);
        let plain = load_with("neg0", &img, &[]).unwrap();
        assert_eq!(plain.data(), [OCCUPIED, FREE, UNKNOWN]);
        for negate in ["1", "true", "yes"] {
            let map = load_with(&format!("neg-{negate}"), &img, &[("negate", negate)]).unwrap();
            // p = v/255: 0 → 0 free, 254 → 0.996 occupied, 205 → 0.80 occupied.
            assert_eq!(map.data(), [FREE, OCCUPIED, OCCUPIED], "negate: {negate}");
        }
    }

    #[test]
    fn scale_and_raw_modes() {
        let img = p5(5, 1, &[0, 255, 128, 200, 230]);
        let th = [("occupied_thresh", "0.8"), ("free_thresh", "0.2")];
        let scale = load_with("scale", &img, &[th[0], th[1], ("mode", "scale")]).unwrap();
        // p = 127/255 → 100·(0.498 − 0.2)/0.6 = 49.7; 55/255 → 2.6; 25/255 < 0.2 free.
        assert_eq!(scale.data(), [OCCUPIED, FREE, 50, 3, FREE]);
        assert_eq!(scale.mode(), MapMode::Scale);
        assert_eq!(scale.free_fraction(), 0.4);
        let trinary = load_with("trinary", &img, &[th[0], th[1]]).unwrap();
        assert_eq!(trinary.data(), [OCCUPIED, FREE, UNKNOWN, UNKNOWN, FREE]);
        let raw = load_with(
            "raw",
            &p5(5, 1, &[0, 50, 100, 101, 255]),
            &[("mode", "raw")],
        )
        .unwrap();
        assert_eq!(raw.data(), [0, 50, 100, UNKNOWN, UNKNOWN]);
        assert!(raw.is_occupied(2, 0) && !raw.is_occupied(1, 0));
    }

    #[test]
    fn absolute_image_paths_and_yaw() {
        let dir = TempDir::new("abs");
        let img = dir.write("img.pgm", p5(2, 2, &[0, 254, 254, 254]));
        let other = TempDir::new("abs-yaml");
        let yaml_path = other.write(
            "m.yaml",
            yaml(
                img.to_str().unwrap(),
                &[
                    ("origin", "[1, 2, 1.5707963267948966]"),
                    ("negate", "false"),
                ],
            ),
        );
        let map = OccupancyMap::load(&yaml_path).unwrap();
        assert_eq!(map.origin(), Pose2::new(1.0, 2.0, PI / 2.0));
        // Map x points along world y, map y along world −x: cell (0, 1), the image's
        // top-left pixel, covers world x ∈ [0.8, 0.9], y ∈ [2.0, 2.1].
        assert_eq!(map.world_to_cell(0.85, 2.05), Some((0, 1)));
        assert_eq!(map.world_to_cell(0.95, 2.05), Some((0, 0)));
        assert_eq!(map.world_to_cell(1.05, 2.05), None);
        assert!(map.is_occupied(0, 1));
        let [x, y] = map.cell_centre(0, 1);
        assert!((x - 0.85).abs() < 1e-12 && (y - 2.05).abs() < 1e-12);
    }

    #[test]
    fn bad_keys_are_refused_with_their_line() {
        let img = p5(1, 1, &[0]);
        let cases: &[(&[(&str, &str)], &str)] = &[
            (
                &[("occupied_thresh", "1.5")],
                ":5: occupied_thresh 1.5 is outside [0, 1]",
            ),
            (
                &[("free_thresh", "-0.1")],
                "free_thresh -0.1 is outside [0, 1]",
            ),
            (
                &[("free_thresh", "0.7")],
                "free_thresh 0.7 must be below occupied_thresh 0.65",
            ),
            (
                &[("resolution", "0")],
                ":2: resolution 0 m/pixel is not positive",
            ),
            (&[("resolution", "-0.05")], "resolution -0.05 m/pixel"),
            (&[("resolution", ".inf")], "resolution inf m/pixel"),
            (
                &[("resolution", "\"abc\"")],
                ":2: `resolution` should be a number, found the string \"abc\"",
            ),
            (
                &[("resolution", "")],
                "missing key `resolution`; add e.g. `resolution: 0.05`",
            ),
            (&[("negate", "")], "missing key `negate`"),
            (
                &[("negate", "maybe")],
                ":4: `negate` should be 0, 1, true or false",
            ),
            (
                &[("mode", "Scale")],
                ":7: unknown mode \"Scale\"; give trinary",
            ),
            (&[("mode", "[1]")], "`mode` should be trinary, scale or raw"),
            (
                &[("origin", "[1.0, 2.0]")],
                ":3: origin should be 3 finite numbers",
            ),
            (
                &[("origin", "[1.0, .nan, 0]")],
                "origin should be 3 finite numbers",
            ),
            (
                &[("origin", "[1.0, x, 0]")],
                "found the list [1.0, \"x\", 0]",
            ),
            (&[("image", "")], "missing key `image`"),
            (&[("image", "42")], "`image` should be a file name"),
        ];
        for (i, (overrides, want)) in cases.iter().enumerate() {
            let (_, m) = message(load_with(&format!("key{i}"), &img, overrides));
            assert!(m.contains(want), "{overrides:?}: {m:?} lacks {want:?}");
            assert!(m.contains("map.yaml"), "{m:?} does not name the file");
        }
    }

    #[test]
    fn malformed_yaml_names_the_line() {
        let dir = TempDir::new("malformed");
        let cases = [
            (
                "image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0\nnegate: 0\n",
                ":4:",
            ),
            ("image: map.pgm\n  resolution: 0.05\n", ":2:"),
            ("image: a\nimage: b\n", "duplicate"),
            ("- 1\n- 2\n", "not a mapping"),
            ("", "the document is empty"),
            ("# only a comment\n", "the document is empty"),
        ];
        for (i, (text, want)) in cases.iter().enumerate() {
            let f = dir.write(&format!("m{i}.yaml"), text);
            let (e, m) = message(OccupancyMap::load(&f));
            assert!(matches!(e, MapError::YamlMalformed { .. }), "{m}");
            assert!(
                m.contains(want) && m.contains(&format!("m{i}.yaml")),
                "{m:?} lacks {want:?}"
            );
        }
        let (e, m) = message(OccupancyMap::load(&dir.0.join("absent.yaml")));
        assert!(
            matches!(e, MapError::YamlUnreadable { .. }) && m.contains("absent.yaml"),
            "{m}"
        );
    }
}
