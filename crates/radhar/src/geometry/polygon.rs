//! Simple polygons and footprints made of their union.

use super::{cross, point_segment_distance, segments_intersect, GeometryError, Point};

/// A simple polygon (possibly non-convex), vertices counter-clockwise [m].
///
/// Built only through [`Polygon::new`], which refuses non-finite coordinates,
/// self-intersections and degenerate shapes.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Polygon {
    vertices: Vec<Point>,
}

/// Smallest area a polygon may enclose [m²]: one square millimetre.
const MIN_AREA: f64 = 1e-6;

impl Polygon {
    /// Validates `vertices` [m] (either orientation) and stores them counter-clockwise.
    ///
    /// ```
    /// use radhar::geometry::Polygon;
    /// assert!(Polygon::new(vec![[0., 0.], [1., 0.], [1., 1.], [0., 1.]]).is_ok());
    /// assert!(Polygon::new(vec![[0., 0.], [1., 1.], [1., 0.], [0., 1.]]).is_err()); // a bow tie
    /// ```
    pub fn new(mut vertices: Vec<Point>) -> Result<Self, GeometryError> {
        if vertices.len() < 3 {
            return Err(GeometryError::TooFewVertices {
                count: vertices.len(),
            });
        }
        if vertices.len() > super::MAX_VERTICES {
            return Err(GeometryError::TooManyVertices {
                count: vertices.len(),
            });
        }
        for (index, v) in vertices.iter().enumerate() {
            if !v[0].is_finite() || !v[1].is_finite() {
                return Err(GeometryError::NonFinite {
                    index,
                    x: v[0],
                    y: v[1],
                });
            }
        }
        let n = vertices.len();
        for i in 0..n {
            if vertices[i] == vertices[(i + 1) % n] {
                return Err(GeometryError::Degenerate {
                    why: format!("vertices {i} and {} coincide", (i + 1) % n),
                });
            }
        }
        for a in 0..n {
            for b in a + 1..n {
                // Neighbouring edges share a vertex by construction.
                if b == a + 1 || (a == 0 && b == n - 1) {
                    continue;
                }
                let (p, q) = (vertices[a], vertices[(a + 1) % n]);
                let (r, s) = (vertices[b], vertices[(b + 1) % n]);
                if segments_intersect(p, q, r, s) {
                    return Err(GeometryError::SelfIntersecting { a, b });
                }
            }
        }
        // The area after the crossings: a bow tie encloses no net area, yet it is
        // self-intersecting rather than flat.
        let area = signed_area(&vertices);
        if area.abs() < MIN_AREA {
            return Err(GeometryError::Degenerate {
                why: format!("area {:.3e} m² is below {MIN_AREA:e} m²", area.abs()),
            });
        }
        // Neighbouring edges folding back onto each other also make a non-simple shape.
        for i in 0..n {
            let (p, q, r) = (
                vertices[(i + n - 1) % n],
                vertices[i],
                vertices[(i + 1) % n],
            );
            let c = cross(p, q, r);
            let dot = (q[0] - p[0]) * (r[0] - q[0]) + (q[1] - p[1]) * (r[1] - q[1]);
            if c == 0.0 && dot < 0.0 {
                return Err(GeometryError::SelfIntersecting {
                    a: (i + n - 1) % n,
                    b: i,
                });
            }
        }
        if area < 0.0 {
            vertices.reverse();
        }
        Ok(Self { vertices })
    }

    /// An axis-aligned rectangle [m].
    pub fn rectangle(x0: f64, y0: f64, x1: f64, y1: f64) -> Result<Self, GeometryError> {
        Self::new(vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    }

    /// The vertices, counter-clockwise [m].
    pub fn vertices(&self) -> &[Point] {
        &self.vertices
    }

    /// The edges as (start, end) pairs [m].
    pub fn edges(&self) -> impl Iterator<Item = (Point, Point)> + '_ {
        let n = self.vertices.len();
        (0..n).map(move |i| (self.vertices[i], self.vertices[(i + 1) % n]))
    }

    /// Enclosed area [m²].
    pub fn area(&self) -> f64 {
        signed_area(&self.vertices)
    }

    /// Whether every interior angle is at most 180°.
    pub fn is_convex(&self) -> bool {
        let n = self.vertices.len();
        (0..n).all(|i| {
            cross(
                self.vertices[i],
                self.vertices[(i + 1) % n],
                self.vertices[(i + 2) % n],
            ) >= 0.0
        })
    }

    /// Whether point `p` [m] lies inside or on the boundary.
    pub fn contains(&self, p: Point) -> bool {
        super::point_in_polygon(&self.vertices, p)
    }

    /// Splits the polygon into convex pieces whose union is the polygon: itself when
    /// convex, else an ear-clipping triangulation with neighbours merged while the
    /// merge stays convex (Hertel–Mehlhorn).
    pub fn convex_pieces(&self) -> Vec<Vec<Point>> {
        if self.is_convex() {
            return vec![self.vertices.clone()];
        }
        let mut pieces: Vec<Vec<Point>> = ear_clip(&self.vertices);
        // Greedy merge of pieces that share an edge, while the union stays convex.
        let mut merged = true;
        while merged {
            merged = false;
            'outer: for a in 0..pieces.len() {
                for b in a + 1..pieces.len() {
                    if let Some(u) = merge_convex(&pieces[a], &pieces[b]) {
                        pieces[a] = u;
                        pieces.swap_remove(b);
                        merged = true;
                        break 'outer;
                    }
                }
            }
        }
        pieces
    }
}

fn signed_area(v: &[Point]) -> f64 {
    let n = v.len();
    (0..n)
        .map(|i| v[i][0] * v[(i + 1) % n][1] - v[(i + 1) % n][0] * v[i][1])
        .sum::<f64>()
        / 2.0
}

/// Ear clipping of a simple counter-clockwise polygon into triangles.
fn ear_clip(vertices: &[Point]) -> Vec<Vec<Point>> {
    let mut idx: Vec<usize> = (0..vertices.len()).collect();
    let mut out = Vec::new();
    let mut guard = 0;
    while idx.len() > 3 && guard < 10 * vertices.len() * vertices.len() {
        guard += 1;
        let n = idx.len();
        let mut clipped = false;
        for k in 0..n {
            let (ia, ib, ic) = (idx[(k + n - 1) % n], idx[k], idx[(k + 1) % n]);
            let (a, b, c) = (vertices[ia], vertices[ib], vertices[ic]);
            if cross(a, b, c) <= 0.0 {
                continue; // reflex or flat: not an ear
            }
            let blocked = idx.iter().any(|&j| {
                j != ia && j != ib && j != ic && {
                    let p = vertices[j];
                    cross(a, b, p) >= 0.0 && cross(b, c, p) >= 0.0 && cross(c, a, p) >= 0.0
                }
            });
            if !blocked {
                out.push(vec![a, b, c]);
                idx.remove(k);
                clipped = true;
                break;
            }
        }
        if !clipped {
            // Only collinear runs are left: drop a flat vertex and go on.
            let k = (0..n)
                .find(|&k| {
                    let (a, b, c) = (idx[(k + n - 1) % n], idx[k], idx[(k + 1) % n]);
                    cross(vertices[a], vertices[b], vertices[c]) == 0.0
                })
                .unwrap_or(0);
            idx.remove(k);
        }
    }
    if idx.len() == 3 {
        let t: Vec<Point> = idx.iter().map(|&i| vertices[i]).collect();
        if cross(t[0], t[1], t[2]) > 0.0 {
            out.push(t);
        }
    }
    out
}

/// The union of two convex counter-clockwise polygons that share an edge, when convex.
fn merge_convex(a: &[Point], b: &[Point]) -> Option<Vec<Point>> {
    let (na, nb) = (a.len(), b.len());
    for i in 0..na {
        let (p, q) = (a[i], a[(i + 1) % na]);
        for j in 0..nb {
            if b[j] == q && b[(j + 1) % nb] == p {
                // Walk a from q round to p, then b from p round to q (shared edge dropped).
                let mut u = Vec::with_capacity(na + nb - 2);
                for k in 0..na {
                    u.push(a[(i + 1 + k) % na]);
                }
                for k in 2..nb {
                    u.push(b[(j + k) % nb]);
                }
                let n = u.len();
                let convex = (0..n).all(|k| cross(u[k], u[(k + 1) % n], u[(k + 2) % n]) >= 0.0);
                return convex.then_some(u);
            }
        }
    }
    None
}

/// A robot footprint: the union of one or more simple polygons [m], robot frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Footprint {
    polygons: Vec<Polygon>,
}

impl Footprint {
    /// A footprint from polygons; refuses an empty list.
    pub fn new(polygons: Vec<Polygon>) -> Result<Self, GeometryError> {
        if polygons.is_empty() {
            return Err(GeometryError::EmptyFootprint);
        }
        Ok(Self { polygons })
    }

    /// A footprint of one polygon given by its vertices [m].
    pub fn from_vertices(vertices: Vec<Point>) -> Result<Self, GeometryError> {
        Self::new(vec![Polygon::new(vertices)?])
    }

    /// The default front-wheel-drive powered wheelchair [m], origin at the drive-axle
    /// midpoint: 1.05 m long (0.30 m ahead of the axle to the footrests, 0.75 m behind
    /// it to the rear), 0.66 m wide, corners chamfered. These are typical outer
    /// dimensions of a mid-size front-wheel-drive chair, not one product's drawing.
    pub fn wheelchair() -> Self {
        let v = vec![
            [0.30, -0.22],
            [0.30, 0.22],
            [0.18, 0.33],
            [-0.70, 0.33],
            [-0.75, 0.28],
            [-0.75, -0.28],
            [-0.70, -0.33],
            [0.18, -0.33],
        ];
        Self {
            polygons: vec![Polygon::new(v).expect("the built-in footprint is valid")],
        }
    }

    /// The default wheelchair with the driver's left arm hanging outside the chair:
    /// a 0.40 m × 0.12 m region beside the left armrest [m].
    pub fn wheelchair_arm_out_left() -> Self {
        let mut f = Self::wheelchair();
        f.polygons
            .push(Polygon::rectangle(-0.35, 0.30, 0.05, 0.45).expect("valid"));
        f
    }

    /// The polygons whose union is the footprint.
    pub fn polygons(&self) -> &[Polygon] {
        &self.polygons
    }

    /// All vertices of all polygons [m].
    pub fn vertices(&self) -> impl Iterator<Item = Point> + '_ {
        self.polygons
            .iter()
            .flat_map(|p| p.vertices().iter().copied())
    }

    /// Largest distance of the footprint from the robot origin [m].
    pub fn radius(&self) -> f64 {
        self.vertices()
            .map(|v| v[0].hypot(v[1]))
            .fold(0.0, f64::max)
    }

    /// Axis-aligned bounds `[xmin, ymin, xmax, ymax]` [m].
    pub fn bounds(&self) -> [f64; 4] {
        self.vertices().fold(
            [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ],
            |b, v| {
                [
                    b[0].min(v[0]),
                    b[1].min(v[1]),
                    b[2].max(v[0]),
                    b[3].max(v[1]),
                ]
            },
        )
    }

    /// Convex pieces of every polygon; their union is the footprint.
    pub fn convex_pieces(&self) -> Vec<Vec<Point>> {
        self.polygons
            .iter()
            .flat_map(|p| p.convex_pieces())
            .collect()
    }

    /// Whether point `p` [m] lies inside or on the footprint.
    pub fn contains(&self, p: Point) -> bool {
        self.polygons.iter().any(|q| q.contains(p))
    }

    /// Distance [m] from `p` [m] to the nearest edge of any polygon.
    fn edge_distance(&self, p: Point) -> f64 {
        self.polygons
            .iter()
            .flat_map(|q| q.edges())
            .map(|(a, b)| point_segment_distance(p, a, b))
            .fold(f64::INFINITY, f64::min)
    }

    /// Distance [m] from `p` [m] to the footprint: 0 inside or on it.
    pub fn distance(&self, p: Point) -> f64 {
        if self.contains(p) {
            0.0
        } else {
            self.edge_distance(p)
        }
    }

    /// Signed distance [m] from `p` [m] to the footprint's outline: negative inside.
    pub fn signed_distance(&self, p: Point) -> f64 {
        let d = self.edge_distance(p);
        if self.contains(p) {
            -d
        } else {
            d
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clockwise_input_is_reoriented() {
        let p = Polygon::new(vec![[0., 0.], [0., 1.], [1., 1.], [1., 0.]]).unwrap();
        assert!(p.area() > 0.0);
    }

    #[test]
    fn bad_polygons_are_refused() {
        assert!(matches!(
            Polygon::new(vec![[0., 0.], [1., 0.]]),
            Err(GeometryError::TooFewVertices { .. })
        ));
        assert!(matches!(
            Polygon::new(vec![[0., 0.], [f64::NAN, 0.], [0., 1.]]),
            Err(GeometryError::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            Polygon::new(vec![[0., 0.], [1., 0.], [2., 0.]]),
            Err(GeometryError::Degenerate { .. })
        ));
        assert!(matches!(
            Polygon::new(vec![[0., 0.], [2., 0.], [2., 2.], [1., -1.], [0., 2.]]),
            Err(GeometryError::SelfIntersecting { .. })
        ));
        assert!(matches!(
            Polygon::new(vec![[0., 0.], [1., 1.], [1., 0.], [0., 1.]]),
            Err(GeometryError::SelfIntersecting { .. })
        ));
        assert!(Footprint::new(vec![]).is_err());
    }

    #[test]
    fn convex_pieces_cover_an_l_shape() {
        let l = Polygon::new(vec![
            [0., 0.],
            [2., 0.],
            [2., 1.],
            [1., 1.],
            [1., 2.],
            [0., 2.],
        ])
        .unwrap();
        assert!(!l.is_convex());
        let pieces = l.convex_pieces();
        let area: f64 = pieces.iter().map(|p| signed_area(p)).sum();
        assert!((area - l.area()).abs() < 1e-12);
        for p in &pieces {
            let q = Polygon::new(p.clone()).unwrap();
            assert!(q.is_convex());
        }
        assert!(pieces.len() <= 3);
    }

    #[test]
    fn default_wheelchair_is_convex_and_sized() {
        let f = Footprint::wheelchair();
        assert!(f.polygons()[0].is_convex());
        let b = f.bounds();
        assert!((b[2] - b[0] - 1.05).abs() < 1e-12 && (b[3] - b[1] - 0.66).abs() < 1e-12);
        assert!(f.contains([0.0, 0.0]) && !f.contains([0.5, 0.0]));
    }
}
