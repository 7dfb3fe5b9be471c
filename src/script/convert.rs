//! Rhai values to Rust values, for every Rhai function: one converter per kind of value and
//! one message style (`` `x` must be a number, got string ``). A converter checks the type
//! only; the ranges and combinations of an operation's options are checked once, by the
//! operation's spec (in the core or the executor), for the command and for Rhai alike.

use super::api::{BallRef, Vec3R, R};
use crate::core::{vec3, Vec3};
use crate::exec::BallSelection;
use rhai::{Dynamic, Map};

/// A number from a Rhai value (int or float).
pub fn as_f64(d: &Dynamic) -> Option<f64> {
    if let Ok(f) = d.as_float() {
        return Some(f);
    }
    d.as_int().ok().map(|i| i as f64)
}

/// The balls an option names: a ball group's name, or an array of ball ids or ball handles.
pub fn balls(d: &Dynamic, what: &str) -> R<BallSelection> {
    if let Ok(name) = d.clone().into_string() {
        return Ok(BallSelection::Group(name));
    }
    let a = d
        .as_array_ref()
        .map_err(|t| format!("`{what}` must be a group name or an array of ball ids, got {t}"))?;
    let ids = a
        .iter()
        .map(|x| match x.clone().try_cast::<BallRef>() {
            Some(b) => Ok(b.id),
            None => {
                let id = x
                    .as_int()
                    .map_err(|t| format!("`{what}` holds a {t}, expected ball ids"))?;
                u32::try_from(id).map_err(|_| format!("no ball has id {id}"))
            }
        })
        .collect::<Result<Vec<u32>, String>>()?;
    Ok(BallSelection::Ids(ids))
}

/// A number (int or float).
pub fn num(d: &Dynamic, what: &str) -> R<f64> {
    as_f64(d).ok_or_else(|| format!("`{what}` must be a number, got {}", d.type_name()).into())
}

/// An integer (an int, or a float with no fraction).
pub fn int(d: &Dynamic, what: &str) -> R<i64> {
    match (d.as_int(), as_f64(d)) {
        (Ok(i), _) => Ok(i),
        (_, Some(f)) if f.fract() == 0.0 && f.abs() < 9e15 => Ok(f as i64),
        _ => Err(format!("`{what}` must be an integer, got {}", d.type_name()).into()),
    }
}

/// `true` or `false`.
pub fn flag(d: &Dynamic, what: &str) -> R<bool> {
    d.as_bool()
        .map_err(|t| format!("`{what}` must be true or false, got {t}").into())
}

/// A string.
pub fn text(d: &Dynamic, what: &str) -> R<String> {
    d.clone()
        .into_string()
        .map_err(|t| format!("`{what}` must be a string, got {t}").into())
}

/// Numbers from a number or an array of numbers, as many as given (the spec checks the
/// count, with the message the command gives).
pub fn reals(d: &Dynamic, what: &str) -> R<Vec<f64>> {
    if let Some(x) = as_f64(d) {
        return Ok(vec![x]);
    }
    let a = d
        .as_array_ref()
        .map_err(|t| format!("`{what}` must be a number or an array of numbers, got {t}"))?;
    a.iter().map(|x| num(x, what)).collect()
}

/// Exactly `n` numbers: an array of `n` (or, for `n == 1`, a plain number).
pub fn numbers(d: &Dynamic, n: usize, what: &str) -> R<Vec<f64>> {
    if n == 1 {
        if let Some(x) = as_f64(d) {
            return Ok(vec![x]);
        }
    }
    let a = d
        .as_array_ref()
        .map_err(|t| format!("`{what}` must be an array of {n} numbers, got {t}"))?;
    if a.len() != n {
        return Err(format!("`{what}` must have {n} numbers, got {}", a.len()).into());
    }
    a.iter().map(|x| num(x, what)).collect()
}

/// A box `[xl, xu, yl, yu, zl, zu]` as its lower and upper corner, m.
pub fn box_of(d: &Dynamic, what: &str) -> R<(Vec3, Vec3)> {
    let e = numbers(d, 6, what)?;
    Ok((vec3(e[0], e[2], e[4]), vec3(e[1], e[3], e[5])))
}

/// A vector from a `vec3` or an array of three numbers.
pub fn to_vec3(d: &Dynamic, what: &str) -> R<Vec3> {
    if let Some(v) = d.clone().try_cast::<Vec3R>() {
        return Ok(vec3(v.x, v.y, v.z));
    }
    if let Ok(a) = d.as_array_ref() {
        if a.len() == 3 {
            if let (Some(x), Some(y), Some(z)) = (as_f64(&a[0]), as_f64(&a[1]), as_f64(&a[2])) {
                return Ok(vec3(x, y, z));
            }
        }
    }
    Err(format!(
        "`{what}` must be a vec3 or an array of 3 numbers, got {}",
        d.type_name()
    )
    .into())
}

/// [`to_vec3`], refusing infinite or NaN components.
pub fn finite_vec3(d: &Dynamic, what: &str) -> R<Vec3> {
    let v = to_vec3(d, what)?;
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(format!("`{what}` must have finite components").into())
    }
}

/// A vector as a Rhai `vec3`.
pub fn v3r(v: &Vec3) -> Vec3R {
    Vec3R {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

/// Refuses a key of `m` that is not in `allowed` (see [`unknown_key`]).
pub fn check_keys(m: &Map, allowed: &[&str], what: &str) -> R<()> {
    match m.keys().find(|k| !allowed.contains(&k.as_str())) {
        Some(k) => Err(unknown_key(k, allowed, what)),
        None => Ok(()),
    }
}

/// `` what: unknown option `k` ``, with the nearest allowed key and the whole list.
pub fn unknown_key(k: &str, allowed: &[&str], what: &str) -> Box<rhai::EvalAltResult> {
    let hint = crate::lang::parse::suggest(k, allowed.iter().copied())
        .map(|n| format!("; did you mean `{n}`?"))
        .unwrap_or_default();
    format!(
        "{what}: unknown option `{k}`{hint} (options: {})",
        allowed.join(", ")
    )
    .into()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rhai::Array;

    /// The message of a refusal, as a script's error shows it.
    fn msg<T: std::fmt::Debug>(r: R<T>) -> String {
        super::super::rhai_message_nopos(&r.unwrap_err())
    }

    #[test]
    fn one_message_style() {
        let s = Dynamic::from("x".to_string());
        let e = msg(num(&s, "radius"));
        assert!(
            e.starts_with("`radius` must be a number, got string"),
            "{e}"
        );
        let e = msg(int(&Dynamic::from(1.5), "number"));
        assert!(e.starts_with("`number` must be an integer, got f64"), "{e}");
        assert_eq!(int(&Dynamic::from(3.0), "number").unwrap(), 3);
        let a: Array = vec![Dynamic::from(1_i64), Dynamic::from(2.5)];
        assert_eq!(
            reals(&Dynamic::from(a.clone()), "slice").unwrap(),
            [1.0, 2.5]
        );
        let e = msg(numbers(&Dynamic::from(a), 6, "box"));
        assert!(e.starts_with("`box` must have 6 numbers, got 2"), "{e}");
        let e = msg(finite_vec3(
            &Dynamic::from(Vec3R {
                x: f64::NAN,
                y: 0.0,
                z: 0.0,
            }),
            "vel",
        ));
        assert!(e.starts_with("`vel` must have finite components"), "{e}");
        let mut m = Map::new();
        m.insert("radus".into(), Dynamic::from(1.0));
        let e = msg(check_keys(&m, &["radius", "number"], "generate"));
        assert!(
            e.starts_with(
                "generate: unknown option `radus`; did you mean `radius`? (options: radius, number)"
            ),
            "{e}"
        );
    }
}
