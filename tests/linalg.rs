//! The fixed-size 3x3 and 6x6 kernels of `linalg` against faer itself, live: on pseudo-random
//! matrices of twelve families (2.4 * 10^5 of 3x3, 6 * 10^4 of 6x6: several scales, a mix of huge
//! and tiny entries, subnormals, small integers with ties, near-singular, rank-deficient, zero and
//! non-finite matrices) the kernels' LU factors and row permutations, their solutions (`solve3`,
//! `LuFactors::<6>::solve`, `solve_in_place` with one and three right-hand sides) and their
//! `SingularPivot` decisions (index, pivot, scale) equal faer's bit for bit. NaN results are
//! compared as NaN (their payload and sign are not specified by Rust or LLVM).

use losloc::linalg::{self, faer_reference, Lu3, SingularPivot, PIVOT_RTOL};

/// Matrices per family.
const PER_FAMILY: usize = 20_000;

/// SplitMix64: a small deterministic generator, enough for test matrices.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1).
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    /// Uniform integer in [0, n).
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }

    fn matrix<const N: usize>(&mut self, scale: f64) -> [[f64; N]; N] {
        std::array::from_fn(|_| std::array::from_fn(|_| self.uniform() * scale))
    }
}

#[derive(Clone, Copy, Debug)]
enum Family {
    Uniform(f64),
    WideExponents,
    Subnormal,
    SmallIntegers,
    NearSingular,
    RankDeficient,
    SparseOrZero,
    NonFinite,
}

const FAMILIES: [Family; 12] = [
    Family::Uniform(1.0),
    Family::Uniform(1e-150),
    Family::Uniform(1e150),
    Family::Uniform(1e300),
    Family::Uniform(3e-300),
    Family::WideExponents,
    Family::Subnormal,
    Family::SmallIntegers,
    Family::NearSingular,
    Family::RankDeficient,
    Family::SparseOrZero,
    Family::NonFinite,
];

fn draw<const N: usize>(family: Family, rng: &mut Rng) -> [[f64; N]; N] {
    match family {
        Family::Uniform(scale) => rng.matrix(scale),
        // Each entry its own power of ten in [1e-300, 1e300].
        Family::WideExponents => std::array::from_fn(|_| {
            std::array::from_fn(|_| rng.uniform() * 10f64.powi(rng.below(601) as i32 - 300))
        }),
        // Subnormal entries, some normal ones: reciprocals of pivots overflow.
        Family::Subnormal => std::array::from_fn(|_| {
            std::array::from_fn(|_| {
                let e = if rng.below(4) == 0 { -300 } else { -315 };
                rng.uniform() * 10f64.powi(e)
            })
        }),
        // Ties in the pivot search and exact zeros.
        Family::SmallIntegers => {
            std::array::from_fn(|_| std::array::from_fn(|_| rng.below(5) as f64 - 2.0))
        }
        // A row near a combination of the others, at a relative distance that straddles
        // PIVOT_RTOL (1e-17 to 1e-10).
        Family::NearSingular => {
            let mut a = rng.matrix(1.0);
            let (alpha, beta) = (rng.uniform(), rng.uniform());
            let eps = 10f64.powi(-(rng.below(8) as i32) - 10);
            let r = rng.below(N as u64) as usize;
            let (p, q) = ((r + 1) % N, (r + 2) % N);
            a[r] = std::array::from_fn(|j| alpha * a[p][j] + beta * a[q][j] + eps * rng.uniform());
            transpose_half_the_time(a, rng)
        }
        // Exactly rank-deficient: a row that is a power-of-two multiple of another, a zero row,
        // or a rank-1 outer product.
        Family::RankDeficient => {
            let mut a = rng.matrix(1.0);
            let r = rng.below(N as u64) as usize;
            match rng.below(3) {
                0 => {
                    let f = 2f64.powi(rng.below(7) as i32 - 3);
                    a[r] = a[(r + 1) % N].map(|v| v * f);
                }
                1 => a[r] = [0.0; N],
                _ => {
                    let (u, v) = (rng.matrix::<N>(1.0)[0], rng.matrix::<N>(1.0)[0]);
                    a = std::array::from_fn(|i| std::array::from_fn(|j| u[i] * v[j]));
                }
            }
            transpose_half_the_time(a, rng)
        }
        // Zero, or zero but for one to N entries.
        Family::SparseOrZero => {
            let mut a = [[0.0; N]; N];
            for _ in 0..rng.below(N as u64 + 1) {
                a[rng.below(N as u64) as usize][rng.below(N as u64) as usize] = rng.uniform();
            }
            a
        }
        // One or two entries NaN or infinite in an otherwise ordinary matrix.
        Family::NonFinite => {
            let mut a = rng.matrix(1.0);
            for _ in 0..=rng.below(2) {
                let v = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][rng.below(3) as usize];
                a[rng.below(N as u64) as usize][rng.below(N as u64) as usize] = v;
            }
            a
        }
    }
}

fn transpose_half_the_time<const N: usize>(a: [[f64; N]; N], rng: &mut Rng) -> [[f64; N]; N] {
    if rng.below(2) == 0 {
        a
    } else {
        std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]))
    }
}

/// A right-hand side at a random scale (1e-10 to 1e10, sometimes 1e300).
fn rhs<const N: usize>(rng: &mut Rng) -> [f64; N] {
    let scale = if rng.below(16) == 0 {
        1e300
    } else {
        10f64.powi(rng.below(21) as i32 - 10)
    };
    std::array::from_fn(|_| rng.uniform() * scale)
}

/// Bit equality, NaN equal to NaN.
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

fn same_all(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same(*x, *y))
}

fn same_error(a: &SingularPivot, b: &SingularPivot) -> bool {
    a.index == b.index && same(a.pivot, b.pivot) && same(a.scale, b.scale)
}

fn same_result<T>(
    a: &Result<T, SingularPivot>,
    b: &Result<T, SingularPivot>,
    eq: impl Fn(&T, &T) -> bool,
) -> bool {
    match (a, b) {
        (Ok(x), Ok(y)) => eq(x, y),
        (Err(e), Err(f)) => same_error(e, f),
        _ => false,
    }
}

fn column_major(a: &[[f64; 3]; 3]) -> [f64; 9] {
    std::array::from_fn(|k| a[k % 3][k / 3])
}

/// Outcomes of one family: factorizations that passed, failed at each pivot, and solutions that
/// were not finite.
#[derive(Debug, Default)]
struct Tally {
    ok: usize,
    singular_at: [usize; 3],
    other_fusion_differs: usize,
}

/// Checks one matrix (and its right-hand sides) against faer; panics with the case on a mismatch.
fn check(a: &[[f64; 3]; 3], rng: &mut Rng, tally: &mut Tally) {
    // The factorization (Lu3, used by newton3) and its pivot decisions.
    let ours = Lu3::factor(a).map(|lu| lu.factors());
    let theirs = faer_reference::lu3_factor(a);
    let eq =
        |x: &([f64; 9], [usize; 3]), y: &([f64; 9], [usize; 3])| same_all(&x.0, &y.0) && x.1 == y.1;
    assert!(
        same_result(&ours, &theirs, eq),
        "Lu3::factor of {a:?}: kernel {ours:?}, faer {theirs:?}"
    );
    match &theirs {
        Ok(_) => tally.ok += 1,
        Err(e) => tally.singular_at[e.index] += 1,
    }
    let other = faer_reference::lu3_factor_other_fusion(a);
    if !same_result(&other, &theirs, eq) {
        tally.other_fusion_differs += 1;
    }
    // solve3: the kernel's factors and Lu3's substitution against faer's factors and the same.
    let b = rhs::<3>(rng);
    let (x, y) = (linalg::solve3(a, b), faer_reference::solve3(a, b));
    assert!(
        same_result(&x, &y, |u, v| same_all(u, v)),
        "solve3 of {a:?}, {b:?}: kernel {x:?}, faer {y:?}"
    );
    // solve_in_place with one and three right-hand sides: faer's triangular solves.
    let b1 = rhs::<3>(rng);
    let b3 = rhs::<9>(rng);
    for b in [&b1[..], &b3[..]] {
        let nrhs = b.len() / 3;
        let (mut am, mut bm) = (column_major(a), b.to_vec());
        let (mut af, mut bf) = (column_major(a), b.to_vec());
        let x = linalg::solve_in_place(&mut am, 3, &mut bm, nrhs);
        let y = faer_reference::solve_in_place(&mut af, 3, &mut bf, nrhs);
        assert!(
            same_result(&x, &y, |_, _| true) && same_all(&am, &af) && same_all(&bm, &bf),
            "solve_in_place of {a:?}, {b:?}: kernel {x:?} {am:?} {bm:?}, faer {y:?} {af:?} {bf:?}"
        );
    }
}

#[test]
fn kernel_has_faers_bits_and_decisions() {
    let mut rng = Rng(0x1a2b_3c4d);
    let mut total = Tally::default();
    let mut tallies = Vec::new();
    for family in FAMILIES {
        let mut tally = Tally::default();
        for _ in 0..PER_FAMILY {
            check(&draw(family, &mut rng), &mut rng, &mut tally);
        }
        let singular: usize = tally.singular_at.iter().sum();
        assert_eq!(tally.ok + singular, PER_FAMILY);
        // Each family exercises what it is for.
        match family {
            Family::Uniform(_) | Family::SmallIntegers => {
                assert!(tally.ok > PER_FAMILY / 2, "{family:?}: {tally:?}")
            }
            // Entries 600 orders apart: mostly singular under the relative test, at every pivot.
            Family::WideExponents => assert!(
                tally.ok > 0 && tally.singular_at.iter().all(|&n| n > 100),
                "{family:?}: {tally:?}"
            ),
            Family::NearSingular => assert!(
                tally.ok > PER_FAMILY / 10 && tally.singular_at[2] > PER_FAMILY / 10,
                "{family:?}: {tally:?}"
            ),
            Family::RankDeficient => {
                assert!(
                    tally.ok == 0 && singular == PER_FAMILY,
                    "{family:?}: {tally:?}"
                )
            }
            Family::SparseOrZero => {
                assert!(
                    tally.singular_at[0] > PER_FAMILY / 4,
                    "{family:?}: {tally:?}"
                )
            }
            Family::NonFinite => assert_eq!(tally.ok, 0, "{family:?}: {tally:?}"),
            Family::Subnormal => {}
        }
        total.ok += tally.ok;
        tallies.push(format!("{family:?}: {tally:?}"));
        total.other_fusion_differs += tally.other_fusion_differs;
        for i in 0..3 {
            total.singular_at[i] += tally.singular_at[i];
        }
    }
    // Every pivot decision occurs, and the comparison can tell one rounding of the update from
    // two: the kernel with the other fusion than faer's differs from faer on many matrices.
    println!("{}", tallies.join("\n"));
    assert!(total.singular_at.iter().all(|&n| n > 1000), "{total:?}");
    assert!(
        total.other_fusion_differs > FAMILIES.len() * PER_FAMILY / 100,
        "{total:?}"
    );
}

#[test]
fn fused_on_this_cpu_as_faer() {
    // pulp (faer's dispatch) picks a SIMD level with FMA on x86-64 with avx2 and fma, and on NEON;
    // the kernel's notion must agree with what the CPU offers.
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        let v3 = has!("avx")
            && has!("avx2")
            && has!("fma")
            && has!("bmi1")
            && has!("bmi2")
            && has!("lzcnt");
        assert_eq!(faer_reference::fuses(), v3);
    }
    #[cfg(target_arch = "aarch64")]
    assert!(faer_reference::fuses());
}

#[test]
fn known_systems_and_decisions() {
    // A worked system; a tie in the first column keeps the upper row (faer's strict `>`).
    let a = [[2.0, 1.0, -1.0], [-3.0, -1.0, 2.0], [-2.0, 1.0, 2.0]];
    let x = linalg::solve3(&a, [8.0, -11.0, -3.0]).unwrap();
    for (v, e) in x.iter().zip([2.0, 3.0, -1.0]) {
        assert!((v - e).abs() < 1e-14, "{x:?}");
    }
    let tie = [[1.0, 2.0, 0.0], [-1.0, 0.0, 1.0], [0.5, 1.0, 3.0]];
    assert_eq!(Lu3::factor(&tie).unwrap().factors().1, [0, 1, 2]);
    // A pivot just above and just below the threshold.
    for (d, ok) in [(2e-13, true), (5e-14, false)] {
        let a = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, d]];
        let r = Lu3::factor(&a);
        assert_eq!(r.is_ok(), ok, "{d}: {r:?}");
        if let Err(e) = r {
            assert_eq!((e.index, e.pivot, e.scale), (2, d, 1.0));
            assert!(e.pivot <= PIVOT_RTOL * e.scale);
        }
    }
    // Zero and infinite matrices fail at pivot 0 before any factorization.
    let zero = Lu3::factor(&[[0.0; 3]; 3]).unwrap_err();
    assert_eq!((zero.index, zero.pivot, zero.scale), (0, 0.0, 0.0));
    let mut inf = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    inf[1][2] = f64::INFINITY;
    assert_eq!(Lu3::factor(&inf).unwrap_err().index, 0);
    // A solution that overflows is an error, not an infinity.
    let tiny = [[1e-300, 0.0, 0.0], [0.0, 1e-300, 0.0], [0.0, 0.0, 1e-300]];
    let mut am = column_major(&tiny);
    let mut b = [1e300, 1.0, 1.0];
    assert_eq!(
        linalg::solve_in_place(&mut am, 3, &mut b, 1)
            .unwrap_err()
            .index,
        2
    );
}

/// Matrices per family for the 6x6 kernel.
const PER_FAMILY6: usize = 5_000;

/// Outcomes of one family of 6x6 matrices.
#[derive(Debug, Default)]
struct Tally6 {
    ok: usize,
    singular_at: [usize; 6],
    other_fusion_differs: usize,
}

/// Checks one 6x6 matrix (and right-hand sides) against faer; panics with the case on a mismatch.
fn check6(a: &[[f64; 6]; 6], rng: &mut Rng, tally: &mut Tally6) {
    use linalg::LuFactors;
    // `a` is taken column by column, as LuFactors takes it.
    let ours = LuFactors::<6>::factor(a);
    let theirs = faer_reference::lu_factors(a);
    let eq = |x: &LuFactors<6>, y: &LuFactors<6>| {
        let (xl, xp, xq) = faer_reference::lu_factors_parts(x);
        let (yl, yp, yq) = faer_reference::lu_factors_parts(y);
        same_all(xl.as_flattened(), yl.as_flattened()) && xp == yp && xq == yq
    };
    assert!(
        same_result(&ours, &theirs, eq),
        "LuFactors::<6>::factor of {a:?}: kernel {ours:?}, faer {theirs:?}"
    );
    match &theirs {
        Ok(_) => tally.ok += 1,
        Err(e) => tally.singular_at[e.index] += 1,
    }
    let other = faer_reference::lu6_factor_other_fusion(a);
    let differs = match (&other, &theirs) {
        (Ok((lu, perm)), Ok(f)) => {
            let (fl, fp, _) = faer_reference::lu_factors_parts(f);
            !same_all(lu, fl.as_flattened()) || perm != fp
        }
        (Err(e), Err(f)) => !same_error(e, f),
        _ => true,
    };
    tally.other_fusion_differs += usize::from(differs);
    // The solve over the factors (chord Newton, the ml fit) and solve_in_place (1 and 3 rhs).
    if let (Ok(f), Ok(g)) = (&ours, &theirs) {
        let b = rhs::<6>(rng);
        let (x, y) = (f.solve(&b), faer_reference::lu_factors_solve(g, &b));
        assert!(
            same_result(&x, &y, |u, v| same_all(u, v)),
            "LuFactors::<6>::solve of {a:?}, {b:?}: kernel {x:?}, faer {y:?}"
        );
    }
    let b1 = rhs::<6>(rng);
    let b3 = rhs::<18>(rng);
    for b in [&b1[..], &b3[..]] {
        let nrhs = b.len() / 6;
        let (mut am, mut bm) = (a.as_flattened().to_vec(), b.to_vec());
        let (mut af, mut bf) = (a.as_flattened().to_vec(), b.to_vec());
        let x = linalg::solve_in_place(&mut am, 6, &mut bm, nrhs);
        let y = faer_reference::solve_in_place(&mut af, 6, &mut bf, nrhs);
        assert!(
            same_result(&x, &y, |_, _| true) && same_all(&am, &af) && same_all(&bm, &bf),
            "solve_in_place of {a:?}, {b:?}: kernel {x:?} {am:?} {bm:?}, faer {y:?} {af:?} {bf:?}"
        );
    }
}

#[test]
fn kernel6_has_faers_bits_and_decisions() {
    let mut rng = Rng(0x6a6b_6c6d);
    let mut total = Tally6::default();
    let mut tallies = Vec::new();
    for family in FAMILIES {
        let mut tally = Tally6::default();
        for _ in 0..PER_FAMILY6 {
            check6(&draw(family, &mut rng), &mut rng, &mut tally);
        }
        let singular: usize = tally.singular_at.iter().sum();
        assert_eq!(tally.ok + singular, PER_FAMILY6);
        match family {
            Family::Uniform(_) | Family::SmallIntegers => {
                assert!(tally.ok > PER_FAMILY6 / 2, "{family:?}: {tally:?}")
            }
            Family::NearSingular => assert!(
                tally.ok > PER_FAMILY6 / 10 && singular > PER_FAMILY6 / 10,
                "{family:?}: {tally:?}"
            ),
            Family::RankDeficient => assert_eq!(singular, PER_FAMILY6, "{family:?}: {tally:?}"),
            Family::NonFinite => assert_eq!(tally.ok, 0, "{family:?}: {tally:?}"),
            _ => {}
        }
        total.ok += tally.ok;
        total.other_fusion_differs += tally.other_fusion_differs;
        for i in 0..6 {
            total.singular_at[i] += tally.singular_at[i];
        }
        tallies.push(format!("{family:?}: {tally:?}"));
    }
    // Every pivot can be the first singular one, and one rounding of the update is told from two.
    println!("{}", tallies.join("\n"));
    assert!(total.singular_at.iter().all(|&n| n > 100), "{total:?}");
    assert!(
        total.other_fusion_differs > FAMILIES.len() * PER_FAMILY6 / 100,
        "{total:?}"
    );
}
