//! The board as the synthetic camera's texture: the light plate with its grain, the printed
//! route and hole numbers, dark wall footprints, black holes and the wooden frame around the
//! plate, painted once per level (the markers stand higher, on the frame's top, and are drawn
//! apart).

use crate::level::Level;

/// Colours of the red, green, blue and yellow markers.
pub const MARKER_COLOURS: [[u8; 3]; 4] =
    [[215, 35, 35], [35, 170, 60], [40, 70, 215], [235, 205, 35]];
/// Radius of a printed marker, metres.
pub const MARKER_RADIUS: f64 = 0.005;
/// Height of the markers above the playing surface, metres: they sit on the board's frame,
/// whose top stands this much above the surface (as the game's scene draws it).
pub const MARKER_HEIGHT: f64 = 0.012;

/// Texture resolution, metres per texel: a little finer than a camera pixel on the board (0.6 mm);
/// finer costs render time in cache misses (docs/tuning.md#texel).
const TEXEL: f64 = 0.0005;
const PLATE: [u8; 3] = [222, 192, 142];
const WALL: [u8; 3] = [92, 62, 38];
const HOLE: [u8; 3] = [12, 10, 8];
const FRAME_WOOD: [u8; 3] = [120, 82, 50];
/// What lies around the board (the table).
pub const FLOOR: [u8; 3] = [40, 40, 44];
/// Width of the wooden frame around the surface, metres.
const FRAME: f64 = crate::level::validate::FRAME_WIDTH;

/// The printed route's and numbers' ink, and the line's width, metres.
const INK: [u8; 3] = [54, 44, 40];
const ROUTE_WIDTH: f64 = 0.0012;
/// A printed digit's dot, metres: digits 5 dots (4 mm) tall.
const DIGIT_DOT: f64 = 0.0008;
/// Digits 0–9 in 3 × 5 dots, a row a byte (high bit left).
const DIGITS: [[u8; 5]; 10] = [
    [0b111, 0b101, 0b101, 0b101, 0b111],
    [0b010, 0b110, 0b010, 0b010, 0b111],
    [0b111, 0b001, 0b111, 0b100, 0b111],
    [0b111, 0b001, 0b111, 0b001, 0b111],
    [0b101, 0b101, 0b111, 0b001, 0b001],
    [0b111, 0b100, 0b111, 0b001, 0b111],
    [0b111, 0b100, 0b111, 0b101, 0b111],
    [0b111, 0b001, 0b010, 0b010, 0b010],
    [0b111, 0b101, 0b111, 0b101, 0b111],
    [0b111, 0b101, 0b111, 0b001, 0b111],
];

/// The level's holes in the order the route passes them (by the route's nearest point).
fn holes_along(level: &Level) -> Vec<&crate::level::Hole> {
    let along = |c: [f64; 2]| {
        let (mut best, mut at, mut run) = (f64::MAX, 0.0, 0.0);
        for seg in level.path.windows(2) {
            let (a, b) = (seg[0], seg[1]);
            let d = crate::level::geometry::point_segment_distance(c, a, b);
            if d < best {
                (best, at) = (d, run);
            }
            run += ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        }
        at
    };
    let mut holes: Vec<(f64, &crate::level::Hole)> =
        level.holes.iter().map(|h| (along(h.centre), h)).collect();
    holes.sort_by(|a, b| a.0.total_cmp(&b.0));
    holes.into_iter().map(|(_, h)| h).collect()
}

/// The painted board, covering the frame around the surface too (the markers sit there).
pub struct BoardTexture {
    texels: Vec<[u8; 3]>,
    width: usize,
    height: usize,
}

impl BoardTexture {
    pub fn paint(level: &Level) -> BoardTexture {
        let [w, d] = level.surface;
        let (width, height) = (
            ((w + 2.0 * FRAME) / TEXEL).ceil() as usize,
            ((d + 2.0 * FRAME) / TEXEL).ceil() as usize,
        );
        let mut texels = vec![PLATE; width * height];
        for ty in 0..height {
            for tx in 0..width {
                // Wood grain: stripes along x that wander as the wood's rings do.
                let (fx, fy) = (tx as f64, ty as f64);
                let wave = 3.0 * (fx * 0.004 + fy * 0.001).sin() + 1.5 * (fx * 0.011).sin();
                let grain = (8.0 * ((fy * 0.05 + wave).sin() + (fy * 0.013).sin())) as i32;
                let (x, y) = (tx as f64 * TEXEL - FRAME, ty as f64 * TEXEL - FRAME);
                let on_surface = x >= 0.0 && y >= 0.0 && x < w && y < d;
                texels[ty * width + tx] = if on_surface {
                    PLATE.map(|v| (v as i32 + grain).clamp(0, 255) as u8)
                } else {
                    FRAME_WOOD
                };
            }
        }
        let mut texture = BoardTexture {
            texels,
            width,
            height,
        };
        for wall in &level.walls {
            let (a, b, half) = (wall.from, wall.to, wall.thickness / 2.0);
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let centre = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
            texture.fill(centre, len / 2.0 + half, WALL, |p| {
                crate::level::geometry::point_segment_distance(p, a, b) <= half
            });
        }
        texture.print_route(&level.path);
        for hole in &level.holes {
            let (c, r) = (hole.centre, hole.radius);
            texture.fill(c, r, HOLE, |p| {
                (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) <= r * r
            });
        }
        for (number, hole) in holes_along(level).into_iter().enumerate() {
            let at = [hole.centre[0] + hole.radius + 0.002, hole.centre[1] - 0.002];
            texture.print_number(number + 1, at);
        }
        texture
    }

    /// The route's printed line along `path`.
    fn print_route(&mut self, path: &[[f64; 2]]) {
        let half = ROUTE_WIDTH / 2.0;
        for seg in path.windows(2) {
            let (a, b) = (seg[0], seg[1]);
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let centre = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
            self.fill(centre, len / 2.0 + half, INK, |p| {
                crate::level::geometry::point_segment_distance(p, a, b) <= half
            });
        }
    }

    /// `number` printed with its lower-left corner at `at` (board metres), as the boards number
    /// their holes.
    fn print_number(&mut self, number: usize, at: [f64; 2]) {
        let digits: Vec<usize> = number
            .to_string()
            .bytes()
            .map(|b| (b - b'0') as usize)
            .collect();
        for (k, &d) in digits.iter().enumerate() {
            for (row, bits) in DIGITS[d].iter().enumerate() {
                for col in 0..3 {
                    if bits & (0b100 >> col) == 0 {
                        continue;
                    }
                    // Rows from the top; the board's y runs away from the player.
                    let x = at[0] + (4 * k + col) as f64 * DIGIT_DOT;
                    let y = at[1] + (4 - row) as f64 * DIGIT_DOT;
                    let c = [x + DIGIT_DOT / 2.0, y + DIGIT_DOT / 2.0];
                    self.fill(c, DIGIT_DOT, INK, |p| {
                        (p[0] - c[0]).abs() <= DIGIT_DOT / 2.0
                            && (p[1] - c[1]).abs() <= DIGIT_DOT / 2.0
                    });
                }
            }
        }
    }

    /// Paints `colour` where `inside` holds, within `radius` of `centre` (board metres).
    fn fill(
        &mut self,
        centre: [f64; 2],
        radius: f64,
        colour: [u8; 3],
        inside: impl Fn([f64; 2]) -> bool,
    ) {
        let range = |c: f64, n: usize| {
            (
                ((c - radius + FRAME) / TEXEL).floor().max(0.0) as usize,
                (((c + radius + FRAME) / TEXEL).ceil() as usize).min(n),
            )
        };
        let ((x0, x1), (y0, y1)) = (range(centre[0], self.width), range(centre[1], self.height));
        for ty in y0..y1 {
            for tx in x0..x1 {
                let p = [
                    (tx as f64 + 0.5) * TEXEL - FRAME,
                    (ty as f64 + 0.5) * TEXEL - FRAME,
                ];
                if inside(p) {
                    self.texels[ty * self.width + tx] = colour;
                }
            }
        }
    }

    /// Texel coordinates (continuous) of board point (x, y), metres.
    #[inline(always)]
    pub fn texel_of(&self, x: f32, y: f32) -> [f32; 2] {
        let s = 1.0 / TEXEL as f32;
        [(x + FRAME as f32) * s, (y + FRAME as f32) * s]
    }

    /// The colour of texel (tx, ty); the floor beyond the texture.
    #[inline(always)]
    pub fn texel(&self, tx: i32, ty: i32) -> [u8; 3] {
        if (tx as u32) < self.width as u32 && (ty as u32) < self.height as u32 {
            self.texels[ty as usize * self.width + tx as usize]
        } else {
            FLOOR
        }
    }

    /// The colour at board point (x, y), metres; the floor beyond the frame.
    #[inline(always)]
    pub fn at(&self, x: f32, y: f32) -> [u8; 3] {
        let tx = (x + FRAME as f32) * (1.0 / TEXEL as f32);
        let ty = (y + FRAME as f32) * (1.0 / TEXEL as f32);
        if tx >= 0.0 && ty >= 0.0 && (tx as usize) < self.width && (ty as usize) < self.height {
            self.texels[ty as usize * self.width + tx as usize]
        } else {
            FLOOR
        }
    }
}
