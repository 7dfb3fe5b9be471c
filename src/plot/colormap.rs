//! Colour maps, tick placement and number formatting with SI prefixes.

/// An sRGB colour with alpha, 8 bits per channel (straight, not premultiplied).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rgba(pub u8, pub u8, pub u8, pub u8);

impl Rgba {
    /// Opaque colour from `0xRRGGBB`.
    pub const fn hex(v: u32) -> Rgba {
        Rgba((v >> 16) as u8, (v >> 8) as u8, v as u8, 255)
    }
    /// The same colour with alpha `a`.
    pub const fn alpha(self, a: u8) -> Rgba {
        Rgba(self.0, self.1, self.2, a)
    }
    /// `#rrggbb`.
    pub fn css(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
    /// Mix towards `o` by `t` in [0, 1].
    pub fn mix(self, o: Rgba, t: f32) -> Rgba {
        let l = |a: u8, b: u8| {
            (a as f32 + (b as f32 - a as f32) * t)
                .round()
                .clamp(0.0, 255.0) as u8
        };
        Rgba(
            l(self.0, o.0),
            l(self.1, o.1),
            l(self.2, o.2),
            l(self.3, o.3),
        )
    }
    /// Relative luminance-like brightness in [0, 1] (for choosing a readable outline).
    pub fn brightness(self) -> f32 {
        (0.299 * self.0 as f32 + 0.587 * self.1 as f32 + 0.114 * self.2 as f32) / 255.0
    }
}

/// Black.
pub const BLACK: Rgba = Rgba(0, 0, 0, 255);
/// White.
pub const WHITE: Rgba = Rgba(255, 255, 255, 255);

pub use crate::lang::fields::Colormap;

const STRESS: &[u32] = &[
    0xf7fbff, 0xdeebf7, 0xc6dbef, 0x9ecae1, 0x6baed6, 0x4292c6, 0x2171b5, 0x08519c, 0x08306b,
];
const SPEED: &[u32] = &[
    0xffffcc, 0xffeda0, 0xfed976, 0xfeb24c, 0xfd8d3c, 0xfc4e2a, 0xe31a1c, 0xbd0026, 0x800026,
];
const VIRIDIS: &[u32] = &[
    0x440154, 0x482878, 0x3e4989, 0x31688e, 0x26828e, 0x1f9e89, 0x35b779, 0x6ece58, 0xb5de2b,
    0xfde725,
];
const DISPLACEMENT: &[u32] = &[
    0xffffe5, 0xf7fcb9, 0xd9f0a3, 0xaddd8e, 0x78c679, 0x41ab5d, 0x238443, 0x006837, 0x004529,
];
const GREYS: &[u32] = &[
    0xf0f0f0, 0xd9d9d9, 0xbdbdbd, 0x969696, 0x737373, 0x525252, 0x252525,
];
const DIVERGING: &[u32] = &[
    0x2166ac, 0x67a9cf, 0xd1e5f0, 0xf7f7f7, 0xfddbc7, 0xef8a62, 0xb2182b,
];
const STRESS_SIGNED: &[u32] = &[
    0xb2182b, 0xef8a62, 0xfddbc7, 0xf7f7f7, 0xd1e5f0, 0x67a9cf, 0x2166ac,
];
const TAB10: &[u32] = &[
    0x1f77b4, 0xff7f0e, 0x2ca02c, 0xd62728, 0x9467bd, 0x8c564b, 0xe377c2, 0x7f7f7f, 0xbcbd22,
    0x17becf,
];

impl Colormap {
    fn anchors(self) -> &'static [u32] {
        match self {
            Colormap::Stress => STRESS,
            Colormap::Speed => SPEED,
            Colormap::Viridis => VIRIDIS,
            Colormap::Displacement => DISPLACEMENT,
            Colormap::Greys => GREYS,
            Colormap::Diverging => DIVERGING,
            Colormap::StressSigned => STRESS_SIGNED,
            Colormap::Categorical => TAB10,
        }
    }

    /// Colour at `t` in [0, 1] (clamped; NaN gives the lowest colour), linear between anchors.
    pub fn at(self, t: f64) -> Rgba {
        let a = self.anchors();
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let x = t * (a.len() - 1) as f64;
        let k = (x.floor() as usize).min(a.len() - 2);
        Rgba::hex(a[k]).mix(Rgba::hex(a[k + 1]), (x - k as f64) as f32)
    }

    /// Colour of category `k` (cycles through ten).
    pub fn category(k: usize) -> Rgba {
        Rgba::hex(TAB10[k % TAB10.len()])
    }
}

/// Linear map of values onto a colour map.
#[derive(Clone, Copy, Debug)]
pub struct Scale {
    /// Value at the low end of the map.
    pub lo: f64,
    /// Value at the high end.
    pub hi: f64,
    /// The map.
    pub map: Colormap,
}

impl Scale {
    /// The colour of value `v`.
    pub fn color(&self, v: f64) -> Rgba {
        let span = self.hi - self.lo;
        let t = if span > 0.0 {
            (v - self.lo) / span
        } else {
            0.0
        };
        self.map.at(t)
    }
}

/// About `n` "nice" tick values (1, 2, 5 × 10^k steps) covering [lo, hi].
pub fn ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![lo];
    }
    let raw = (hi - lo) / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    // The nice step nearest to the raw one (on a log scale).
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .min_by(|a, b| (a / raw).ln().abs().total_cmp(&(b / raw).ln().abs()))
        .unwrap_or(mag);
    let first = (lo / step).ceil() * step;
    let mut out = Vec::new();
    let mut k = 0;
    loop {
        let v = first + k as f64 * step;
        if v > hi + step * 1e-9 {
            break;
        }
        // Snap values like 0.30000000000000004 and -0.
        let v = (v / step).round() * step;
        out.push(if v.abs() < step * 1e-9 { 0.0 } else { v });
        k += 1;
        if k > 1000 {
            break;
        }
    }
    out
}

/// An SI prefix for values up to `max_abs` in `unit`: (factor to divide by, prefixed unit).
/// Units without a prefixable base (`-`, `""`, counts) keep factor 1.
pub fn si_prefix(max_abs: f64, unit: &str) -> (f64, String) {
    // Masses take their prefix on the gram (mg, not µkg).
    if unit == "kg" {
        let (f, u) = si_prefix(max_abs * 1e3, "g");
        return (f * 1e-3, u);
    }
    let prefixable = matches!(
        unit,
        "Pa" | "m" | "N" | "m/s" | "J" | "s" | "g" | "N/m" | "Pa/m"
    );
    if !(prefixable && max_abs.is_finite() && max_abs > 0.0) {
        return (1.0, unit.to_string());
    }
    let table: &[(f64, &str)] = &[
        (1e9, "G"),
        (1e6, "M"),
        (1e3, "k"),
        (1.0, ""),
        (1e-3, "m"),
        (1e-6, "µ"),
        (1e-9, "n"),
    ];
    // Pa stays in Pa below 1 kPa; time and lengths use milli/micro.
    for &(f, p) in table {
        if max_abs >= f * 0.9999 {
            if unit == "m" && f > 1.0 {
                return (1.0, unit.into());
            }
            return (f, format!("{p}{unit}"));
        }
    }
    (1e-9, format!("n{unit}"))
}

/// Format tick values with as many decimals as their spacing needs (no exponent for values
/// between 1e-4 and 1e6 after scaling).
pub fn format_ticks(values: &[f64]) -> Vec<String> {
    let step = if values.len() > 1 {
        (values[1] - values[0]).abs()
    } else {
        values.first().map(|v| v.abs()).unwrap_or(1.0)
    };
    let max = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if max >= 1e6 || (max > 0.0 && max < 1e-4) {
        return values.iter().map(|v| format!("{v:.2e}")).collect();
    }
    let decimals = if step > 0.0 {
        (-(step.log10().floor())).max(0.0) as usize
    } else {
        0
    };
    let decimals = if step > 0.0
        && ((step * 10f64.powi(decimals as i32)).round() - step * 10f64.powi(decimals as i32)).abs()
            > 1e-6
    {
        decimals + 1
    } else {
        decimals
    };
    values
        .iter()
        .map(|v| format!("{:.*}", decimals.min(8), v))
        .collect()
}

/// Three significant digits, trailing zeros dropped: `164`, `8`, `0.901`, `1.25e-7`.
pub fn sig3(v: f64) -> String {
    let a = v.abs();
    if !v.is_finite() {
        return format!("{v}");
    }
    if a == 0.0 {
        return "0".into();
    }
    if a != 0.0 && !(1e-3..1e6).contains(&a) {
        return format!("{v:.2e}");
    }
    let s = if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else {
        let d = (-(a.log10().floor()) as usize + 2).min(12);
        format!("{v:.d$}")
    };
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A value with an SI prefix for titles: `6.48 MPa`, `164 ms`.
pub fn si(value: f64, unit: &str) -> String {
    let (f, u) = si_prefix(value.abs(), unit);
    format!("{} {u}", sig3(value / f))
}

/// A range with one SI prefix: `0 to 8 mm`.
pub fn si_range(lo: f64, hi: f64, unit: &str) -> String {
    let (f, u) = si_prefix(lo.abs().max(hi.abs()), unit);
    format!("{} to {} {u}", sig3(lo / f), sig3(hi / f))
}
