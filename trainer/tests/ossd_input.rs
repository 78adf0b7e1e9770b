//! OSSD's input does not shrink with the LBSSD recipe's spline: with a 4-basis recipe (the TOSCA
//! and transfer recipes) OSSD still sees geometry vectors with half the eigenpairs as bases,
//! computed exactly as Eq. 5 gives them, and the fitted map encodes a shape end to end.

use lbssd_trainer::encoding::descriptors::geometry_vectors;
use lbssd_trainer::evaluation::methods::fit_method;
use lbssd_trainer::evaluation::methods::{Descriptors, Fitted, MethodKind};
use lbssd_trainer::evaluation::prepare::prepare;
use lbssd_trainer::geometry::shapes::worm::{worm, WormParams};
use lbssd_trainer::geometry::spectrum::PreparedShape;
use lbssd_trainer::learning::data::training_data;
use lbssd_trainer::learning::recipe::{ossd_bases, TrainConfig};

fn shapes(eigenpairs: usize) -> Vec<PreparedShape> {
    let params = WormParams {
        rings: 24,
        around: 12,
        cap_rings: 2,
        ..WormParams::default()
    };
    (0..3)
        .map(|p| {
            let mesh = worm(&params, p, 11);
            prepare(&format!("worm{p}"), "worm", mesh, eigenpairs, None, 1).unwrap()
        })
        .collect()
}

fn config(bases: u16, eigenpairs: usize) -> TrainConfig {
    TrainConfig {
        eigenpairs,
        bases,
        references: 40,
        pairs: 4_000,
        epochs: 1,
        batch: 512,
        ..TrainConfig::tosca_recipe(16)
    }
}

#[test]
fn ossd_gets_its_own_geometry_vectors_under_a_four_basis_recipe() {
    let s = 30;
    let shapes = shapes(s);
    let cfg = config(4, s);
    assert_eq!(ossd_bases(&cfg), 15);
    let data = training_data(&shapes, &cfg).unwrap();
    assert_eq!(data.spec.bases(), 4);
    assert_eq!(data.ossd_spline.bases, 15);
    let g = data
        .ossd_geometry
        .as_ref()
        .expect("OSSD's block differs from LBSSD's");
    let total: usize = shapes.iter().map(|p| p.mesh.vertices.len()).sum();
    assert_eq!((g.nrows(), g.ncols()), (15, total));
    // Stacked in shape order, each block exactly Eq. 5 on OSSD's spline.
    let mut col = 0;
    for p in &shapes {
        let want =
            geometry_vectors(&data.ossd_spline, &p.values[..s], p.vectors.subcols(0, s)).unwrap();
        assert_eq!(g.columns(col, want.ncols()).into_owned(), want);
        col += want.ncols();
    }
    let fitted = fit_method(MethodKind::OssdLsh, 16, &shapes, &data, &cfg, &mut |_| {});
    let Fitted::OssdLsh(map, _) = &fitted else {
        panic!("OSSD-LSH fitted as another method");
    };
    assert_eq!(map.spline, data.ossd_spline);
    assert_eq!(map.mlp.inputs(), 15);
    let Descriptors::Binary(codes) = fitted
        .describe(&shapes[0].values, shapes[0].vectors.as_ref())
        .unwrap()
    else {
        panic!("OSSD-LSH gives binary codes");
    };
    assert_eq!(codes.len(), shapes[0].mesh.vertices.len());
    assert_eq!(codes.bits(), 16);
}

#[test]
fn ossd_shares_the_lbssd_block_when_the_recipe_has_enough_bases() {
    let s = 30;
    let shapes = shapes(s);
    let data = training_data(&shapes, &config(15, s)).unwrap();
    assert_eq!(data.ossd_spline, data.spline);
    assert!(data.ossd_geometry.is_none());
}
