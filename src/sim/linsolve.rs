//! Linear solvers for the Rosenbrock stage systems (1/(hγ) I − J) u = r.
//!
//! # Dense
//!
//! [`DenseLu`]: Gaussian elimination with partial pivoting on a row-major copy. It is written
//! out here because `nalgebra`'s generic dynamic LU took about 200 µs on the 62 × 62 matrix of
//! the bearing model, where this loop takes a fraction of that.
//!
//! # Reduced to the positions (second-order structure)
//!
//! For y = (q, v) with q' = v the Jacobian is J = [[0, I], [A, B]] (A = ∂v'/∂q, B = ∂v'/∂v).
//! With c = 1/(hγ) the stage system
//!
//! ```text
//! c u_q − u_v = r_q,   −A u_q + (c I − B) u_v = r_v
//! ```
//!
//! reduces, by eliminating u_v = c u_q − r_q, to the half-size system
//!
//! ```text
//! (c² I − c B − A) u_q = r_v + (c I − B) r_q
//! ```
//!
//! which [`Reduced`] factorises densely (31 × 31 for the 8-ball bearing instead of 62 × 62).
//!
//! # Arrowhead (Schur complement)
//!
//! In the bearing model the reduced matrix S = c² I − c B − A couples each ball's three
//! coordinates only to themselves and to the 7 global coordinates (shaft x, y; pedestal x, y;
//! cage x, y, θ): S is an arrowhead matrix with 3 × 3 diagonal blocks D_j, border blocks C_j
//! (global rows) and R_j (global columns), and the global block G. [`Arrowhead`] factorises each
//! D_j, forms the Schur complement G − Σ_j C_j D_j⁻¹ R_j and factorises that (7 × 7); a solve
//! is z_j = D_j⁻¹ r_j, u_g = (Schur)⁻¹ (r_g − Σ_j C_j z_j), u_j = z_j − D_j⁻¹ R_j u_g. The cost
//! grows linearly with the number of balls instead of cubically.
//!
//! ```
//! use angle_diag::sim::linsolve::DenseLu;
//! let mut lu = DenseLu::new(2);
//! lu.matrix_mut().copy_from_slice(&[0.0, 2.0, 1.0, 1.0]); // rows [0 2], [1 1]
//! assert!(lu.factor());
//! let mut b = [4.0, 3.0];
//! lu.solve(&mut b);
//! assert!((b[0] - 1.0).abs() < 1e-15 && (b[1] - 2.0).abs() < 1e-15);
//! ```

#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;

/// Dense LU with partial pivoting, planned for one size.
#[derive(Debug, Clone)]
pub struct DenseLu {
    n: usize,
    a: Vec<f64>,
    piv: Vec<usize>,
}

impl DenseLu {
    /// Plans an n × n factorisation.
    pub fn new(n: usize) -> Self {
        Self {
            n,
            a: vec![0.0; n * n],
            piv: vec![0; n],
        }
    }

    /// The matrix to factor, row-major; overwritten by the factors.
    pub fn matrix_mut(&mut self) -> &mut [f64] {
        &mut self.a
    }

    /// Factorises in place; false if a pivot is zero or not finite.
    pub fn factor(&mut self) -> bool {
        let n = self.n;
        let a = &mut self.a;
        for k in 0..n {
            let mut p = k;
            let mut best = a[k * n + k].abs();
            for i in k + 1..n {
                let v = a[i * n + k].abs();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            if !(best > 0.0 && best.is_finite()) {
                return false;
            }
            self.piv[k] = p;
            if p != k {
                for j in 0..n {
                    a.swap(k * n + j, p * n + j);
                }
            }
            let inv = 1.0 / a[k * n + k];
            let (top, bottom) = a.split_at_mut((k + 1) * n);
            let row_k = &top[k * n..k * n + n];
            for i in 0..n - k - 1 {
                let row = &mut bottom[i * n..i * n + n];
                let l = row[k] * inv;
                row[k] = l;
                if l != 0.0 {
                    for j in k + 1..n {
                        row[j] -= l * row_k[j];
                    }
                }
            }
        }
        true
    }

    /// Solves A x = b in place with the factors.
    pub fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        let a = &self.a;
        for k in 0..n {
            let p = self.piv[k];
            if p != k {
                b.swap(k, p);
            }
        }
        for i in 0..n {
            let mut s = b[i];
            for j in 0..i {
                s -= a[i * n + j] * b[j];
            }
            b[i] = s;
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for j in i + 1..n {
                s -= a[i * n + j] * b[j];
            }
            b[i] = s / a[i * n + i];
        }
    }
}

/// How the stage systems are solved.
#[derive(Debug, Clone)]
pub enum StageSolver {
    /// Dense LU of the full matrix.
    Dense(DenseLu),
    /// Reduction to the positions, then a dense LU of the half-size matrix.
    Reduced(Reduced),
    /// Reduction to the positions, then the arrowhead Schur-complement solve.
    Arrowhead(Box<Arrowhead>),
    /// The same solve, unrolled for the bearing's layout: the globals first (at most
    /// [`BALL_GLOBALS_MAX`]), then contiguous 3 × 3 ball blocks.
    Balls(Box<BallArrowhead>),
}

/// Most globals the unrolled [`BallArrowhead`] handles.
pub const BALL_GLOBALS_MAX: usize = 8;
const NG: usize = BALL_GLOBALS_MAX;

/// The arrowhead solve with fixed-size blocks: globals 0..ng, then blocks of three. Same
/// algebra as [`Arrowhead`], with explicit inverses of the 3 × 3 blocks (adjugate) and of the
/// Schur complement (from a pivoted LU), so that each of the six stage solves per step is
/// a few hundred multiply-adds over contiguous rows.
#[derive(Debug, Clone)]
pub struct BallArrowhead {
    nq: usize,
    ng: usize,
    nb: usize,
    c: f64,
    /// Rows of B for the globals, each over all nq columns.
    b_glob: Vec<f64>,
    /// Rows of B for the block coordinates: globals, then the row's own block.
    b_blk: Vec<([f64; NG], [f64; 3])>,
    d_inv: Vec<[[f64; 3]; 3]>,
    /// X_k = D_k⁻¹ R_k (3 × ng).
    x: Vec<[[f64; NG]; 3]>,
    /// C_k (ng × 3).
    cb: Vec<[[f64; 3]; NG]>,
    schur: DenseLu,
    schur_inv: [[f64; NG]; NG],
    u: Vec<f64>,
}

impl BallArrowhead {
    fn new(nq: usize, ng: usize) -> Self {
        let nb = (nq - ng) / 3;
        Self {
            nq,
            ng,
            nb,
            c: 0.0,
            b_glob: vec![0.0; ng * nq],
            b_blk: vec![([0.0; NG], [0.0; 3]); 3 * nb],
            d_inv: vec![[[0.0; 3]; 3]; nb],
            x: vec![[[0.0; NG]; 3]; nb],
            cb: vec![[[0.0; 3]; NG]; nb],
            schur: DenseLu::new(ng),
            schur_inv: [[0.0; NG]; NG],
            u: vec![0.0; nq],
        }
    }

    fn factor(&mut self, jac: &DMatrix<f64>, c: f64) -> bool {
        let (nq, ng) = (self.nq, self.ng);
        let n = 2 * nq;
        self.c = c;
        let data = jac.as_slice();
        // Column-major: A_ij = J[nq + i, j], B_ij = J[nq + i, nq + j].
        let a = |i: usize, j: usize| data[j * n + nq + i];
        let b = |i: usize, j: usize| data[(nq + j) * n + nq + i];
        let s = |i: usize, j: usize| {
            let d = if i == j { c * c } else { 0.0 };
            d - c * b(i, j) - a(i, j)
        };
        for i in 0..ng {
            for j in 0..nq {
                self.b_glob[i * nq + j] = b(i, j);
            }
        }
        {
            let m = self.schur.matrix_mut();
            for i in 0..ng {
                for j in 0..ng {
                    m[i * ng + j] = s(i, j);
                }
            }
        }
        for k in 0..self.nb {
            let o = ng + 3 * k;
            for r in 0..3 {
                let row = &mut self.b_blk[3 * k + r];
                for j in 0..ng {
                    row.0[j] = b(o + r, j);
                }
                for j in 0..3 {
                    row.1[j] = b(o + r, o + j);
                }
            }
            let mut d = [[0.0; 3]; 3];
            for r in 0..3 {
                for j in 0..3 {
                    d[r][j] = s(o + r, o + j);
                }
            }
            // Adjugate inverse.
            let cof = |r0: usize, r1: usize, c0: usize, c1: usize| {
                d[r0][c0] * d[r1][c1] - d[r0][c1] * d[r1][c0]
            };
            let adj = [
                [cof(1, 2, 1, 2), -cof(0, 2, 1, 2), cof(0, 1, 1, 2)],
                [-cof(1, 2, 0, 2), cof(0, 2, 0, 2), -cof(0, 1, 0, 2)],
                [cof(1, 2, 0, 1), -cof(0, 2, 0, 1), cof(0, 1, 0, 1)],
            ];
            let det = d[0][0] * adj[0][0] + d[0][1] * adj[1][0] + d[0][2] * adj[2][0];
            if !(det.is_finite() && det != 0.0) {
                return false;
            }
            let inv_det = 1.0 / det;
            let inv = &mut self.d_inv[k];
            for r in 0..3 {
                for j in 0..3 {
                    inv[r][j] = adj[r][j] * inv_det;
                }
            }
            let inv = self.d_inv[k];
            let x = &mut self.x[k];
            for j in 0..ng {
                let col = [s(o, j), s(o + 1, j), s(o + 2, j)];
                for r in 0..3 {
                    x[r][j] = inv[r][0] * col[0] + inv[r][1] * col[1] + inv[r][2] * col[2];
                }
            }
            let cb = &mut self.cb[k];
            for i in 0..ng {
                for r in 0..3 {
                    cb[i][r] = s(i, o + r);
                }
            }
            let (x, cb) = (&self.x[k], &self.cb[k]);
            let m = self.schur.matrix_mut();
            for i in 0..ng {
                for j in 0..ng {
                    m[i * ng + j] -= cb[i][0] * x[0][j] + cb[i][1] * x[1][j] + cb[i][2] * x[2][j];
                }
            }
        }
        if !self.schur.factor() {
            return false;
        }
        let mut e = [0.0; NG];
        for j in 0..ng {
            e.fill(0.0);
            e[j] = 1.0;
            self.schur.solve(&mut e[..ng]);
            for i in 0..ng {
                self.schur_inv[i][j] = e[i];
            }
        }
        true
    }

    fn solve(&mut self, rhs: &mut [f64]) {
        let (nq, ng, c) = (self.nq, self.ng, self.c);
        let (rq, rv) = rhs.split_at_mut(nq);
        let u = &mut self.u;
        // w = r_v + (c I − B) r_q, kept in u.
        for i in 0..ng {
            let row = &self.b_glob[i * nq..(i + 1) * nq];
            let mut acc = [0.0f64; 4];
            let chunks = nq / 4;
            for k in 0..chunks {
                for l in 0..4 {
                    acc[l] += row[4 * k + l] * rq[4 * k + l];
                }
            }
            for k in 4 * chunks..nq {
                acc[0] += row[k] * rq[k];
            }
            u[i] = rv[i] + c * rq[i] - ((acc[0] + acc[1]) + (acc[2] + acc[3]));
        }
        let rqg = &rq[..ng];
        for k in 0..self.nb {
            let o = ng + 3 * k;
            for r in 0..3 {
                let (g, own) = &self.b_blk[3 * k + r];
                let mut acc = own[0] * rq[o] + own[1] * rq[o + 1] + own[2] * rq[o + 2];
                for j in 0..ng {
                    acc += g[j] * rqg[j];
                }
                u[o + r] = rv[o + r] + c * rq[o + r] - acc;
            }
        }
        // z_k = D_k⁻¹ w_k; r_g −= C_k z_k.
        let mut rg = [0.0; NG];
        rg[..ng].copy_from_slice(&u[..ng]);
        for k in 0..self.nb {
            let o = ng + 3 * k;
            let inv = &self.d_inv[k];
            let w = [u[o], u[o + 1], u[o + 2]];
            let z = [
                inv[0][0] * w[0] + inv[0][1] * w[1] + inv[0][2] * w[2],
                inv[1][0] * w[0] + inv[1][1] * w[1] + inv[1][2] * w[2],
                inv[2][0] * w[0] + inv[2][1] * w[1] + inv[2][2] * w[2],
            ];
            u[o..o + 3].copy_from_slice(&z);
            let cb = &self.cb[k];
            for i in 0..ng {
                rg[i] -= cb[i][0] * z[0] + cb[i][1] * z[1] + cb[i][2] * z[2];
            }
        }
        let mut ug = [0.0; NG];
        for i in 0..ng {
            let mut acc = 0.0;
            for j in 0..ng {
                acc += self.schur_inv[i][j] * rg[j];
            }
            ug[i] = acc;
        }
        u[..ng].copy_from_slice(&ug[..ng]);
        for k in 0..self.nb {
            let o = ng + 3 * k;
            let x = &self.x[k];
            for r in 0..3 {
                let mut acc = 0.0;
                for j in 0..ng {
                    acc += x[r][j] * ug[j];
                }
                u[o + r] -= acc;
            }
        }
        for i in 0..nq {
            rv[i] = c * u[i] - rq[i];
            rq[i] = u[i];
        }
    }
}

/// The block structure of a position-reduced matrix: global indices and independent blocks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ArrowheadLayout {
    /// Indices (into the positions) of the global coordinates.
    pub globals: Vec<usize>,
    /// Indices of each block; blocks couple only to themselves and to the globals.
    pub blocks: Vec<Vec<usize>>,
}

/// The arrowhead Schur-complement solver (see the module docs).
#[derive(Debug, Clone)]
pub struct Arrowhead {
    nq: usize,
    c: f64,
    /// Columns that can be non-zero in each row of B (globals and the row's own block).
    b_cols: Vec<Vec<usize>>,
    /// B's values at those columns.
    b_vals: Vec<Vec<f64>>,
    layout: ArrowheadLayout,
    /// Factorised diagonal blocks.
    d: Vec<DenseLu>,
    /// Their explicit inverses, row-major (a 3 × 3 multiply is cheaper than a pivoted solve).
    d_inv: Vec<Vec<f64>>,
    /// X_j = D_j⁻¹ R_j, row-major (block size × globals).
    x: Vec<Vec<f64>>,
    /// C_j, row-major (globals × block size).
    cb: Vec<Vec<f64>>,
    schur: DenseLu,
    w: Vec<f64>,
    tmp: Vec<f64>,
}

/// The position-reduced solver.
#[derive(Debug, Clone)]
pub struct Reduced {
    nq: usize,
    c: f64,
    b: Vec<f64>,
    lu: DenseLu,
    tmp: Vec<f64>,
}

impl StageSolver {
    /// Plans the arrowhead solver for n = 2 nq with the given layout of the positions: the
    /// unrolled [`BallArrowhead`] when the globals come first (at most [`BALL_GLOBALS_MAX`]) and
    /// the blocks are contiguous triples after them, the general [`Arrowhead`] otherwise.
    pub fn arrowhead(nq: usize, layout: ArrowheadLayout) -> Self {
        let ng = layout.globals.len();
        let balls = ng <= BALL_GLOBALS_MAX
            && layout.globals.iter().enumerate().all(|(k, &g)| g == k)
            && ng + 3 * layout.blocks.len() == nq
            && layout.blocks.iter().enumerate().all(|(k, bl)| {
                bl.len() == 3 && bl.iter().enumerate().all(|(r, &i)| i == ng + 3 * k + r)
            });
        if balls {
            return StageSolver::Balls(Box::new(BallArrowhead::new(nq, ng)));
        }
        Self::arrowhead_general(nq, layout)
    }

    /// Plans the general arrowhead solver (any index sets), whatever the layout.
    pub fn arrowhead_general(nq: usize, layout: ArrowheadLayout) -> Self {
        let ng = layout.globals.len();
        let mut b_cols: Vec<Vec<usize>> = vec![(0..nq).collect(); nq];
        for bl in &layout.blocks {
            for &i in bl {
                let mut cols = layout.globals.clone();
                cols.extend(bl.iter().copied());
                b_cols[i] = cols;
            }
        }
        let b_vals = b_cols.iter().map(|c| vec![0.0; c.len()]).collect();
        StageSolver::Arrowhead(Box::new(Arrowhead {
            nq,
            c: 0.0,
            b_cols,
            b_vals,
            d: layout
                .blocks
                .iter()
                .map(|bl| DenseLu::new(bl.len()))
                .collect(),
            d_inv: layout
                .blocks
                .iter()
                .map(|bl| vec![0.0; bl.len() * bl.len()])
                .collect(),
            x: layout
                .blocks
                .iter()
                .map(|bl| vec![0.0; bl.len() * ng])
                .collect(),
            cb: layout
                .blocks
                .iter()
                .map(|bl| vec![0.0; bl.len() * ng])
                .collect(),
            schur: DenseLu::new(ng),
            w: vec![0.0; nq],
            tmp: vec![0.0; nq],
            layout,
        }))
    }

    /// Plans a solver of dimension n; with `positions = Some(nq)` (n = 2 nq) the reduced one.
    pub fn new(n: usize, positions: Option<usize>) -> Self {
        match positions {
            Some(nq) if 2 * nq == n => StageSolver::Reduced(Reduced {
                nq,
                c: 0.0,
                b: vec![0.0; nq * nq],
                lu: DenseLu::new(nq),
                tmp: vec![0.0; nq],
            }),
            _ => StageSolver::Dense(DenseLu::new(n)),
        }
    }

    /// Factorises 1/(hγ) I − J with c = 1/(hγ); false if singular.
    pub fn factor(&mut self, jac: &DMatrix<f64>, c: f64) -> bool {
        match self {
            StageSolver::Dense(lu) => {
                let n = jac.nrows();
                let a = lu.matrix_mut();
                for i in 0..n {
                    for j in 0..n {
                        a[i * n + j] = -jac[(i, j)];
                    }
                    a[i * n + i] += c;
                }
                lu.factor()
            }
            StageSolver::Reduced(r) => {
                let nq = r.nq;
                r.c = c;
                let a = r.lu.matrix_mut();
                for i in 0..nq {
                    for j in 0..nq {
                        let bij = jac[(nq + i, nq + j)];
                        r.b[i * nq + j] = bij;
                        a[i * nq + j] = -c * bij - jac[(nq + i, j)];
                    }
                    a[i * nq + i] += c * c;
                }
                r.lu.factor()
            }
            StageSolver::Arrowhead(r) => r.factor(jac, c),
            StageSolver::Balls(r) => r.factor(jac, c),
        }
    }

    /// Solves the factorised system in place.
    pub fn solve(&mut self, rhs: &mut [f64]) {
        match self {
            StageSolver::Dense(lu) => lu.solve(rhs),
            StageSolver::Reduced(r) => {
                let nq = r.nq;
                let (rq, rv) = rhs.split_at_mut(nq);
                for i in 0..nq {
                    let mut s = rv[i] + r.c * rq[i];
                    let row = &r.b[i * nq..i * nq + nq];
                    for j in 0..nq {
                        s -= row[j] * rq[j];
                    }
                    r.tmp[i] = s;
                }
                r.lu.solve(&mut r.tmp);
                for i in 0..nq {
                    rv[i] = r.c * r.tmp[i] - rq[i];
                    rq[i] = r.tmp[i];
                }
            }
            StageSolver::Arrowhead(r) => r.solve(rhs),
            StageSolver::Balls(r) => r.solve(rhs),
        }
    }
}

impl Arrowhead {
    /// S_ij = c² δ_ij − c B_ij − A_ij, read straight from the Jacobian.
    fn s(jac: &DMatrix<f64>, nq: usize, c: f64, i: usize, j: usize) -> f64 {
        let d = if i == j { c * c } else { 0.0 };
        d - c * jac[(nq + i, nq + j)] - jac[(nq + i, j)]
    }

    fn factor(&mut self, jac: &DMatrix<f64>, c: f64) -> bool {
        let nq = self.nq;
        self.c = c;
        for i in 0..nq {
            for (v, &j) in self.b_vals[i].iter_mut().zip(&self.b_cols[i]) {
                *v = jac[(nq + i, nq + j)];
            }
        }
        let g = &self.layout.globals;
        let ng = g.len();
        // Schur complement starts as G.
        {
            let a = self.schur.matrix_mut();
            for (ii, &i) in g.iter().enumerate() {
                for (jj, &j) in g.iter().enumerate() {
                    a[ii * ng + jj] = Self::s(jac, nq, c, i, j);
                }
            }
        }
        for (k, bl) in self.layout.blocks.iter().enumerate() {
            let m = bl.len();
            let dk = &mut self.d[k];
            {
                let a = dk.matrix_mut();
                for (ii, &i) in bl.iter().enumerate() {
                    for (jj, &j) in bl.iter().enumerate() {
                        a[ii * m + jj] = Self::s(jac, nq, c, i, j);
                    }
                }
            }
            if !dk.factor() {
                return false;
            }
            let mut e = [0.0; 8];
            let e = &mut e[..m.min(8)];
            if m > 8 {
                return false;
            }
            let inv = &mut self.d_inv[k];
            for jj in 0..m {
                e.fill(0.0);
                e[jj] = 1.0;
                dk.solve(e);
                for ii in 0..m {
                    inv[ii * m + jj] = e[ii];
                }
            }
            // X = D⁻¹ R with the explicit inverse (a column of R is S[block, global jj]).
            let x = &mut self.x[k];
            let inv = &self.d_inv[k];
            let mut col = [0.0; 8];
            let col = &mut col[..m];
            for (jj, &j) in g.iter().enumerate() {
                for (ii, &i) in bl.iter().enumerate() {
                    col[ii] = Self::s(jac, nq, c, i, j);
                }
                for ii in 0..m {
                    let mut acc = 0.0;
                    for kk in 0..m {
                        acc += inv[ii * m + kk] * col[kk];
                    }
                    x[ii * ng + jj] = acc;
                }
            }
            let cb = &mut self.cb[k];
            for (gi, &i) in g.iter().enumerate() {
                for (ii, &j) in bl.iter().enumerate() {
                    cb[gi * m + ii] = Self::s(jac, nq, c, i, j);
                }
            }
            // Schur −= C X.
            let a = self.schur.matrix_mut();
            for gi in 0..ng {
                for gj in 0..ng {
                    let mut acc = 0.0;
                    for ii in 0..m {
                        acc += cb[gi * m + ii] * x[ii * ng + gj];
                    }
                    a[gi * ng + gj] -= acc;
                }
            }
        }
        self.schur.factor()
    }

    fn solve(&mut self, rhs: &mut [f64]) {
        let nq = self.nq;
        let c = self.c;
        let (rq, rv) = rhs.split_at_mut(nq);
        // Reduced right-hand side w = r_v + (c I − B) r_q, B in its arrowhead pattern.
        for i in 0..nq {
            // Four partial sums: the gathered dot product is latency-bound otherwise.
            let (vals, cols) = (&self.b_vals[i], &self.b_cols[i]);
            let mut acc = [0.0f64; 4];
            let chunks = vals.len() / 4;
            for k in 0..chunks {
                for l in 0..4 {
                    acc[l] += vals[4 * k + l] * rq[cols[4 * k + l]];
                }
            }
            for k in 4 * chunks..vals.len() {
                acc[0] += vals[k] * rq[cols[k]];
            }
            self.w[i] = rv[i] + c * rq[i] - ((acc[0] + acc[1]) + (acc[2] + acc[3]));
        }
        let g = &self.layout.globals;
        let ng = g.len();
        let mut rg = [0.0; 16];
        let rg = &mut rg[..ng];
        for (gi, &i) in g.iter().enumerate() {
            rg[gi] = self.w[i];
        }
        let mut z = [0.0; 8];
        for (k, bl) in self.layout.blocks.iter().enumerate() {
            let m = bl.len();
            let z = &mut z[..m];
            let inv = &self.d_inv[k];
            for ii in 0..m {
                let mut acc = 0.0;
                for (jj, &j) in bl.iter().enumerate() {
                    acc += inv[ii * m + jj] * self.w[j];
                }
                z[ii] = acc;
            }
            for (ii, &i) in bl.iter().enumerate() {
                self.tmp[i] = z[ii];
            }
            let cb = &self.cb[k];
            for gi in 0..ng {
                let mut acc = 0.0;
                for ii in 0..m {
                    acc += cb[gi * m + ii] * z[ii];
                }
                rg[gi] -= acc;
            }
        }
        self.schur.solve(rg);
        for (gi, &i) in g.iter().enumerate() {
            self.tmp[i] = rg[gi];
        }
        for (k, bl) in self.layout.blocks.iter().enumerate() {
            let x = &self.x[k];
            for (ii, &i) in bl.iter().enumerate() {
                let mut acc = 0.0;
                for gj in 0..ng {
                    acc += x[ii * ng + gj] * rg[gj];
                }
                self.tmp[i] -= acc;
            }
        }
        for i in 0..nq {
            rv[i] = c * self.tmp[i] - rq[i];
            rq[i] = self.tmp[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn random_matrix(n: usize, seed: u64) -> DMatrix<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0))
    }

    /// The reference: nalgebra's LU of the full matrix.
    fn reference(jac: &DMatrix<f64>, c: f64, r: &[f64]) -> Vec<f64> {
        let n = jac.nrows();
        let e = DMatrix::identity(n, n) * c - jac;
        let x = e
            .lu()
            .solve(&nalgebra::DVector::from_column_slice(r))
            .unwrap();
        x.iter().copied().collect()
    }

    #[test]
    fn dense_and_reduced_agree_with_nalgebra_on_random_systems() {
        for seed in 0..5u64 {
            let nq = 7 + seed as usize;
            let n = 2 * nq;
            let mut jac = random_matrix(n, seed);
            // Second-order structure: top block [0, I].
            for i in 0..nq {
                for j in 0..n {
                    jac[(i, j)] = if j == nq + i { 1.0 } else { 0.0 };
                }
            }
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(100 + seed);
            let r: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let c = 3.7;
            let want = reference(&jac, c, &r);
            for positions in [None, Some(nq)] {
                let mut s = StageSolver::new(n, positions);
                assert!(s.factor(&jac, c));
                let mut x = r.clone();
                s.solve(&mut x);
                for i in 0..n {
                    assert!(
                        (x[i] - want[i]).abs() < 1e-10 * (1.0 + want[i].abs()),
                        "{positions:?} {i}: {} vs {}",
                        x[i],
                        want[i]
                    );
                }
            }
        }
    }

    #[test]
    fn arrowhead_agrees_with_nalgebra_on_random_arrowhead_systems() {
        for seed in 0..4u64 {
            let (ng, nb, m) = (7, 3 + seed as usize, 3);
            let nq = ng + nb * m;
            let n = 2 * nq;
            let mut jac = random_matrix(n, 10 + seed);
            let block_of = |i: usize| if i < ng { None } else { Some((i - ng) / m) };
            for i in 0..nq {
                for j in 0..n {
                    jac[(i, j)] = if j == nq + i { 1.0 } else { 0.0 };
                }
                // Zero the couplings between different blocks (in both A and B).
                for j in 0..nq {
                    if let (Some(a), Some(b)) = (block_of(i), block_of(j)) {
                        if a != b {
                            jac[(nq + i, j)] = 0.0;
                            jac[(nq + i, nq + j)] = 0.0;
                        }
                    }
                }
            }
            let layout = ArrowheadLayout {
                globals: (0..ng).collect(),
                blocks: (0..nb)
                    .map(|k| (ng + k * m..ng + (k + 1) * m).collect())
                    .collect(),
            };
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(200 + seed);
            let r: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let c = 5.0;
            let want = reference(&jac, c, &r);
            let fast = StageSolver::arrowhead(nq, layout.clone());
            assert!(matches!(fast, StageSolver::Balls(_)));
            for mut s in [fast, StageSolver::arrowhead_general(nq, layout.clone())] {
                assert!(s.factor(&jac, c));
                let mut x = r.clone();
                s.solve(&mut x);
                for i in 0..n {
                    assert!(
                        (x[i] - want[i]).abs() < 1e-9 * (1.0 + want[i].abs()),
                        "{i}: {} vs {}",
                        x[i],
                        want[i]
                    );
                }
            }
        }
    }

    #[test]
    fn singular_matrix_is_reported() {
        let mut lu = DenseLu::new(2);
        lu.matrix_mut().copy_from_slice(&[1.0, 2.0, 2.0, 4.0]);
        assert!(!lu.factor());
    }
}
