// units: oilfield and US customary units to SI and back.
//
//   import "units" as u;
//   let closure = u::psi(940.0);          // Pa
//   let grad = u::psi_per_ft(75.0);       // Pa/m
//   let d = u::inch(0.023);               // m
//   print(u::to_psi(closure));            // 940
//
// Every `NAME(x)` converts x NAME to SI; every `to_NAME(x)` converts x in SI back to NAME.
// Arguments may be integers or floats. Exact definitions (NIST SP 811):
//   1 in = 0.0254 m; 1 ft = 0.3048 m; 1 lb = 0.45359237 kg; g0 = 9.80665 m/s^2;
//   1 lbf = 0.45359237 * 9.80665 N; 1 psi = 1 lbf/in^2; 1 bar = 1e5 Pa;
//   1 US gallon = 231 in^3; 1 bbl (oil) = 42 US gallons; 1 cP = 1e-3 Pa s;
//   1 mD = 9.869233e-16 m^2; 1 ppg (lb/US gal) ; 1 g/cc = 1000 kg/m^3.

const INCH = 0.0254;
const FOOT = 0.3048;
const POUND = 0.45359237;
const G0 = 9.80665;
const LBF = 0.45359237 * 9.80665;
const PSI = 0.45359237 * 9.80665 / (0.0254 * 0.0254);
const GALLON = 231.0 * 0.0254 * 0.0254 * 0.0254;
const BARREL = 42.0 * 231.0 * 0.0254 * 0.0254 * 0.0254;
const MILLIDARCY = 9.869233e-16;

fn f(x) { if type_of(x) == "i64" || type_of(x) == "i32" { x.to_float() } else { x } }

// length
fn inch(x) { f(x) * global::INCH }
fn to_inch(x) { f(x) / global::INCH }
fn ft(x) { f(x) * global::FOOT }
fn to_ft(x) { f(x) / global::FOOT }
fn mm(x) { f(x) * 1e-3 }
fn to_mm(x) { f(x) / 1e-3 }
fn micron(x) { f(x) * 1e-6 }
fn to_micron(x) { f(x) / 1e-6 }
// mass and force
fn lb(x) { f(x) * global::POUND }
fn to_lb(x) { f(x) / global::POUND }
fn lbf(x) { f(x) * global::LBF }
fn to_lbf(x) { f(x) / global::LBF }
// pressure and stress
fn psi(x) { f(x) * global::PSI }
fn to_psi(x) { f(x) / global::PSI }
fn kpsi(x) { f(x) * 1000.0 * global::PSI }
fn to_kpsi(x) { f(x) / (1000.0 * global::PSI) }
fn bar(x) { f(x) * 1e5 }
fn to_bar(x) { f(x) / 1e5 }
fn mpa(x) { f(x) * 1e6 }
fn to_mpa(x) { f(x) / 1e6 }
fn gpa(x) { f(x) * 1e9 }
fn to_gpa(x) { f(x) / 1e9 }
// pressure gradient
fn psi_per_ft(x) { f(x) * global::PSI / global::FOOT }
fn to_psi_per_ft(x) { f(x) * global::FOOT / global::PSI }
// density
fn g_per_cc(x) { f(x) * 1000.0 }
fn to_g_per_cc(x) { f(x) / 1000.0 }
fn ppg(x) { f(x) * global::POUND / global::GALLON }
fn to_ppg(x) { f(x) * global::GALLON / global::POUND }
fn lb_per_ft3(x) { f(x) * global::POUND / (global::FOOT * global::FOOT * global::FOOT) }
fn to_lb_per_ft3(x) { f(x) * (global::FOOT * global::FOOT * global::FOOT) / global::POUND }
// viscosity, permeability
fn cp(x) { f(x) * 1e-3 }
fn to_cp(x) { f(x) / 1e-3 }
fn md(x) { f(x) * global::MILLIDARCY }
fn to_md(x) { f(x) / global::MILLIDARCY }
fn darcy(x) { f(x) * 1000.0 * global::MILLIDARCY }
fn to_darcy(x) { f(x) / (1000.0 * global::MILLIDARCY) }
// volume and rate
fn gallon(x) { f(x) * global::GALLON }
fn to_gallon(x) { f(x) / global::GALLON }
fn bbl(x) { f(x) * global::BARREL }
fn to_bbl(x) { f(x) / global::BARREL }
fn bbl_per_min(x) { f(x) * global::BARREL / 60.0 }
fn to_bbl_per_min(x) { f(x) * 60.0 / global::BARREL }
// angle
fn deg(x) { f(x) * PI() / 180.0 }
fn to_deg(x) { f(x) * 180.0 / PI() }
// mesh size (US sieve) to opening, m: a few standard proppant sieves
fn mesh(n) {
    switch n {
        12 => 1.68e-3, 16 => 1.19e-3, 20 => 0.841e-3, 30 => 0.595e-3, 40 => 0.420e-3,
        50 => 0.297e-3, 70 => 0.210e-3, 100 => 0.149e-3,
        _ => throw `mesh ${n}: known sieves are 12, 16, 20, 30, 40, 50, 70, 100`
    }
}
