//! The public paths of the optimal-control layer from before its split by role still
//! resolve (other crates import them), and name the same items as the new ones.

use gnc::ocp::dense_lu::DenseLu as OldLu;
use gnc::ocp::qp_dense::{DenseQp as OldQp, DenseQpSettings, QpStatus, RowKind};
use gnc::ocp::sqp::{CondensedNlp, IterationStats, QpBackend, SqpReport, SqpSettings, SqpSolver, Status};
use gnc::ocp::transcription_lgl::{Form, LglSettings, LglSolution, LglSolver, LglTranscription};
use nalgebra::DMatrix;

#[test]
fn the_former_paths_name_the_same_items() {
    let _: fn(usize) -> gnc::ocp::dense::lu::DenseLu = OldLu::new;
    let _: fn(usize, DenseQpSettings) -> Result<gnc::ocp::dense::DenseQp, gnc::ocp::OcpError> = OldQp::new;
    // The old QP path solves: min ½x² − x subject to x ≤ ½ gives x = ½.
    let mut qp = OldQp::new(1, DenseQpSettings::default()).unwrap();
    let st = qp
        .solve(
            &DMatrix::from_element(1, 1, 1.0),
            &[-1.0],
            &DMatrix::from_element(1, 1, 1.0),
            &[0.5],
            &[RowKind::Le],
        )
        .unwrap();
    assert_eq!(st, QpStatus::Solved);
    assert!((qp.x()[0] - 0.5).abs() < 1e-15);
    let _ = (
        std::any::type_name::<IterationStats>(),
        std::any::type_name::<SqpReport>(),
        std::any::type_name::<SqpSolver>(),
        std::any::type_name::<LglSolution<1, 1>>(),
        std::any::type_name::<dyn CondensedNlp>(),
        QpBackend::default(),
        SqpSettings::default(),
        Status::Converged,
        Form::Integral,
        LglSettings::default(),
    );
    fn _generic<M, C, P>(_: &LglSolver<M, C, P, 1, 1, 0>, _: &LglTranscription<M, C, P, 1, 1, 0>) {}
}
