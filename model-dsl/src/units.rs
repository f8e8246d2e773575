//! What a parameter's `[unit]` measures.
//!
//! A unit is never converted: every number of a model file is read in m,
//! kg, s and rad. But what it measures decides the checks a value gets (a
//! mass or an inertia must be positive, an angle stays within a full
//! turn), so the spelling must not: `kg m^2`, `kg*m^2`, `kg·m²` and
//! `kg.m^2` are one unit, `rad` and `radians` another. [`Quantity::of_unit`]
//! reads a unit as a product of SI base units with integer powers.

/// The quantity a unit measures, as far as the checks need to know.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// kg.
    Mass,
    /// kg m^2 (a moment of inertia).
    Inertia,
    /// m.
    Length,
    /// rad.
    Angle,
    /// m/s^2 (gravity).
    Acceleration,
    /// Anything else, or a unit this reader does not know.
    Other,
}

/// The largest angle a parameter in radians may have: a full turn. No
/// segment angle is larger, and a number beyond it is degrees typed where
/// radians belong (`phi_foot0 = 157 [rad]`).
pub const MAX_ANGLE_RAD: f64 = std::f64::consts::TAU;

/// Powers of the base units kg, m, s and rad.
type Powers = [i32; 4];

const KG: Powers = [1, 0, 0, 0];
const M: Powers = [0, 1, 0, 0];
const S: Powers = [0, 0, 1, 0];
const RAD: Powers = [0, 0, 0, 1];
/// N = kg m s^-2.
const NEWTON: Powers = [1, 1, -2, 0];

impl Quantity {
    /// The quantity `unit` measures (`Other` for one it cannot read).
    pub fn of_unit(unit: &str) -> Quantity {
        match powers(unit) {
            Some(KG) => Quantity::Mass,
            Some([1, 2, 0, 0]) => Quantity::Inertia,
            Some(M) => Quantity::Length,
            Some(RAD) => Quantity::Angle,
            Some([0, 1, -2, 0]) => Quantity::Acceleration,
            _ => Quantity::Other,
        }
    }
}

/// The base-unit powers of `unit`: factors separated by spaces, `*`, `·`
/// or `.`, each a unit word with an optional power (`^2`, `^-2`, `2`,
/// `²`); every factor after a `/` divides.
fn powers(unit: &str) -> Option<Powers> {
    let text = ascii_powers(unit);
    let mut total = [0; 4];
    for (i, part) in text.split('/').enumerate() {
        let sign = if i == 0 { 1 } else { -1 };
        let factors: Vec<&str> = part
            .split(|c: char| c.is_whitespace() || c == '*' || c == '.')
            .filter(|f| !f.is_empty())
            .collect();
        // `m/` or `/s`: a quotient with a side missing.
        if factors.is_empty() && text.contains('/') {
            return None;
        }
        for factor in factors {
            let (base, power) = factor_powers(factor)?;
            for (t, b) in total.iter_mut().zip(base) {
                *t += sign * power * b;
            }
        }
    }
    Some(total)
}

/// `unit` with superscript powers written as `^n` (`m²` is `m^2`) and the
/// middle dot as a space.
fn ascii_powers(unit: &str) -> String {
    let mut out = String::new();
    let mut in_superscript = false;
    for c in unit.chars() {
        let digit = match c {
            '⁻' => Some('-'),
            '⁰' => Some('0'),
            '¹' => Some('1'),
            '²' => Some('2'),
            '³' => Some('3'),
            '⁴' => Some('4'),
            _ => None,
        };
        match digit {
            Some(d) => {
                if !in_superscript {
                    out.push('^');
                }
                out.push(d);
            }
            None if c == '·' || c == '⋅' => out.push(' '),
            None => out.push(c),
        }
        in_superscript = digit.is_some();
    }
    out
}

/// The largest power a factor may have (`m^2147483647` overflowed the sum).
const MAX_POWER: i32 = 64;

/// One factor: its unit word's base powers and its power.
fn factor_powers(factor: &str) -> Option<(Powers, i32)> {
    let split = factor
        .find(|c: char| !c.is_ascii_alphabetic())
        .unwrap_or(factor.len());
    let power: i32 = match factor.split_at(split) {
        (_, "") => 1,
        (_, rest) => rest.strip_prefix('^').unwrap_or(rest).parse().ok()?,
    };
    // No unit has such powers; the sums below stay far from overflow.
    if power.abs() > MAX_POWER {
        return None;
    }
    let word = &factor[..split];
    Some((base_unit(word)?, power))
}

/// The base powers of a unit word (SI symbols and their names).
fn base_unit(word: &str) -> Option<Powers> {
    Some(match word {
        "kg" | "kilogram" | "kilograms" => KG,
        "m" | "meter" | "meters" | "metre" | "metres" => M,
        "s" | "sec" | "second" | "seconds" => S,
        "rad" | "radian" | "radians" => RAD,
        "N" | "newton" | "newtons" => NEWTON,
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spellings_of_one_unit_are_one_quantity() {
        for unit in [
            "kg m^2", "kg*m^2", "kg·m²", "kg.m^2", "kg m2", "m^2 kg", "N m s^2",
        ] {
            assert_eq!(Quantity::of_unit(unit), Quantity::Inertia, "{unit}");
        }
        for unit in [
            "m/s^2",
            "m s^-2",
            "m/s/s",
            "m s⁻²",
            "N/kg",
            "meters / second^2",
        ] {
            assert_eq!(Quantity::of_unit(unit), Quantity::Acceleration, "{unit}");
        }
        for unit in ["rad", "radians", "radian", " rad "] {
            assert_eq!(Quantity::of_unit(unit), Quantity::Angle, "{unit}");
        }
        for unit in ["kg", "kilograms", "N s^2/m"] {
            assert_eq!(Quantity::of_unit(unit), Quantity::Mass, "{unit}");
        }
        for unit in ["m", "metre", "m^2/m"] {
            assert_eq!(Quantity::of_unit(unit), Quantity::Length, "{unit}");
        }
    }

    #[test]
    fn other_units_and_unreadable_ones_are_other() {
        for unit in [
            "",
            "N m",
            "m/s",
            "s",
            "deg",
            "cm",
            "kg m^x",
            "m/",
            "/s",
            "m^2",
            "1/s",
            "kg^",
            "m^2147483647 m",
            "/m^-2147483648",
        ] {
            assert_eq!(Quantity::of_unit(unit), Quantity::Other, "{unit:?}");
        }
    }
}
