//! Scalar functions of one coordinate, as OpenSim models use them for joint transforms and coordinate couplers:
//! value, first and second derivative (the joint's motion subspace and its rate need both).
//!
//! Semantics follow OpenSim 4 (`OpenSim/Common/*.cpp`), checked against OpenSim 4.6's own `calcValue` and
//! `calcDerivative` in `tests/golden/opensim_oracle.py`:
//! - `SimmSpline`: the Forsythe–Malcolm–Moler cubic spline (end conditions: the third derivative at each end matches
//!   that of the cubic through the four end points; three points: a parabola; two: a line), evaluated with linear
//!   extrapolation beyond the knots (the end slopes), second derivative zero there.
//! - `PiecewiseLinearFunction`: linear between knots, the end segments' slopes beyond them.
//! - `PolynomialFunction`: coefficients from the highest power down (SimTK's `Function::Polynomial`).
//! - `LinearFunction`: `coefficients = slope intercept`.
//! - `MultiplierFunction`: `scale · f(x)`.

use crate::{Error, Result};

/// A scalar function of one variable.
#[derive(Clone, Debug, PartialEq)]
pub enum ScalarFunction {
    Constant(f64),
    /// `slope · x + intercept`.
    Linear {
        slope: f64,
        intercept: f64,
    },
    /// Coefficients from the highest power down: `c[0] x^(n−1) + … + c[n−1]`.
    Polynomial(Vec<f64>),
    /// Knots and per-interval cubic coefficients (`y + b·dx + c·dx² + d·dx³`).
    SimmSpline(Spline),
    PiecewiseLinear {
        x: Vec<f64>,
        y: Vec<f64>,
    },
    /// `scale · f(x)`.
    Multiplier {
        scale: f64,
        function: Box<ScalarFunction>,
    },
}

/// Forsythe–Malcolm–Moler spline coefficients.
#[derive(Clone, Debug, PartialEq)]
pub struct Spline {
    x: Vec<f64>,
    y: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
}

/// Value and first and second derivative of a function at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet {
    pub value: f64,
    pub d1: f64,
    pub d2: f64,
}

impl Jet {
    pub fn constant(value: f64) -> Jet {
        Jet { value, d1: 0.0, d2: 0.0 }
    }
}

fn check_knots(x: &[f64], y: &[f64], what: &str) -> Result<()> {
    if x.len() != y.len() {
        return Err(Error::invalid(what, format!("{} x values but {} y values", x.len(), y.len())));
    }
    if x.len() < 2 {
        return Err(Error::invalid(what, format!("needs at least 2 points, found {}", x.len())));
    }
    if !x.iter().chain(y).all(|v| v.is_finite()) {
        return Err(Error::invalid(what, "every x and y must be a finite number"));
    }
    if let Some(i) = (1..x.len()).find(|&i| x[i] <= x[i - 1]) {
        return Err(Error::invalid(
            what,
            format!("x must increase strictly; x[{}] = {} follows x[{}] = {}", i, x[i], i - 1, x[i - 1]),
        ));
    }
    Ok(())
}

impl Spline {
    /// The FMM spline through `(x, y)`; `x` strictly increasing, at least 2 points. `what` names it in errors.
    pub fn new(x: Vec<f64>, y: Vec<f64>, what: &str) -> Result<Spline> {
        check_knots(&x, &y, what)?;
        let n = x.len();
        let (mut b, mut c, mut d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        if n == 2 {
            let slope = (y[1] - y[0]) / (x[1] - x[0]);
            b[0] = slope;
            b[1] = slope;
            return Ok(Spline { x, y, b, c, d });
        }
        let nm1 = n - 1;
        // Tridiagonal system: b the diagonal, d the off-diagonal, c the right-hand side.
        d[0] = x[1] - x[0];
        c[1] = (y[1] - y[0]) / d[0];
        for i in 1..nm1 {
            d[i] = x[i + 1] - x[i];
            b[i] = 2.0 * (d[i - 1] + d[i]);
            c[i + 1] = (y[i + 1] - y[i]) / d[i];
            c[i] = c[i + 1] - c[i];
        }
        b[0] = -d[0];
        b[nm1] = -d[n - 2];
        c[0] = 0.0;
        c[nm1] = 0.0;
        if n > 3 {
            c[0] = c[2] / (x[3] - x[1]) - c[1] / (x[2] - x[0]);
            c[nm1] = c[n - 2] / (x[nm1] - x[n - 3]) - c[n - 3] / (x[n - 2] - x[n - 4]);
            c[0] = c[0] * d[0] * d[0] / (x[3] - x[0]);
            c[nm1] = -c[nm1] * d[n - 2] * d[n - 2] / (x[nm1] - x[n - 4]);
        }
        for i in 1..n {
            let t = d[i - 1] / b[i - 1];
            b[i] -= t * d[i - 1];
            c[i] -= t * c[i - 1];
        }
        c[nm1] /= b[nm1];
        for i in (0..nm1).rev() {
            c[i] = (c[i] - d[i] * c[i + 1]) / b[i];
        }
        b[nm1] = (y[nm1] - y[n - 2]) / d[n - 2] + d[n - 2] * (c[n - 2] + 2.0 * c[nm1]);
        for i in 0..nm1 {
            b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i]);
            d[i] = (c[i + 1] - c[i]) / d[i];
            c[i] *= 3.0;
        }
        c[nm1] *= 3.0;
        d[nm1] = d[n - 2];
        Ok(Spline { x, y, b, c, d })
    }

    pub fn knots(&self) -> (&[f64], &[f64]) {
        (&self.x, &self.y)
    }

    fn jet(&self, t: f64) -> Jet {
        let n = self.x.len();
        if t < self.x[0] {
            return Jet { value: self.y[0] + (t - self.x[0]) * self.b[0], d1: self.b[0], d2: 0.0 };
        }
        if t > self.x[n - 1] {
            return Jet { value: self.y[n - 1] + (t - self.x[n - 1]) * self.b[n - 1], d1: self.b[n - 1], d2: 0.0 };
        }
        // The interval [x[k], x[k+1]) holding t (the last knot belongs to the last interval).
        let k = match self.x.partition_point(|&xi| xi <= t) {
            0 => 0,
            p => (p - 1).min(n - 2),
        };
        let dx = t - self.x[k];
        let (b, c, d) = (self.b[k], self.c[k], self.d[k]);
        Jet {
            value: self.y[k] + dx * (b + dx * (c + dx * d)),
            d1: b + dx * (2.0 * c + 3.0 * d * dx),
            d2: 2.0 * c + 6.0 * d * dx,
        }
    }
}

impl ScalarFunction {
    /// A piecewise-linear function through `(x, y)`, checked.
    pub fn piecewise_linear(x: Vec<f64>, y: Vec<f64>, what: &str) -> Result<ScalarFunction> {
        check_knots(&x, &y, what)?;
        Ok(ScalarFunction::PiecewiseLinear { x, y })
    }

    /// Value and derivatives at `t`.
    pub fn jet(&self, t: f64) -> Jet {
        match self {
            ScalarFunction::Constant(c) => Jet::constant(*c),
            ScalarFunction::Linear { slope, intercept } => Jet { value: slope * t + intercept, d1: *slope, d2: 0.0 },
            ScalarFunction::Polynomial(c) => {
                // Horner for the value and both derivatives at once.
                let (mut p, mut dp, mut ddp) = (0.0, 0.0, 0.0);
                for &ci in c {
                    ddp = ddp * t + 2.0 * dp;
                    dp = dp * t + p;
                    p = p * t + ci;
                }
                Jet { value: p, d1: dp, d2: ddp }
            }
            ScalarFunction::SimmSpline(s) => s.jet(t),
            ScalarFunction::PiecewiseLinear { x, y } => {
                let n = x.len();
                let k = match x.partition_point(|&xi| xi <= t) {
                    0 => 0,
                    p => (p - 1).min(n - 2),
                };
                let slope = (y[k + 1] - y[k]) / (x[k + 1] - x[k]);
                Jet { value: y[k] + slope * (t - x[k]), d1: slope, d2: 0.0 }
            }
            ScalarFunction::Multiplier { scale, function } => {
                let j = function.jet(t);
                Jet { value: scale * j.value, d1: scale * j.d1, d2: scale * j.d2 }
            }
        }
    }

    /// A short name for messages: OpenSim's element name.
    pub fn type_name(&self) -> &'static str {
        match self {
            ScalarFunction::Constant(_) => "Constant",
            ScalarFunction::Linear { .. } => "LinearFunction",
            ScalarFunction::Polynomial(_) => "PolynomialFunction",
            ScalarFunction::SimmSpline(_) => "SimmSpline",
            ScalarFunction::PiecewiseLinear { .. } => "PiecewiseLinearFunction",
            ScalarFunction::Multiplier { .. } => "MultiplierFunction",
        }
    }
}

/// `f(g(t))` through a chain applied innermost first: `chain[0]` takes `t`, the last gives the result.
pub fn compose(chain: &[ScalarFunction], t: f64) -> Jet {
    let mut jet = Jet { value: t, d1: 1.0, d2: 0.0 };
    for f in chain {
        let outer = f.jet(jet.value);
        // (f∘g)' = f'(g) g',  (f∘g)'' = f''(g) g'² + f'(g) g''.
        jet = Jet { value: outer.value, d1: outer.d1 * jet.d1, d2: outer.d2 * jet.d1 * jet.d1 + outer.d1 * jet.d2 };
    }
    jet
}
