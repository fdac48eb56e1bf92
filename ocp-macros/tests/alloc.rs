//! Evaluation of an emitted model never touches the heap.

mod specs;

use ocp::model::{OcpModel, StageArgs, StageFn};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(|c| c.get())
}

fn evaluate_all(m: &dyn OcpModel, a: &StageArgs<'_>, buf: &mut [f64; 64], w: &[f64; 64]) {
    let fns = [
        StageFn::Dynamics,
        StageFn::StageCost,
        StageFn::TerminalCost,
        StageFn::Path,
        StageFn::StatePath,
        StageFn::Barrier(0),
        StageFn::Barrier(1),
    ];
    for f in fns {
        let info = m.info(f);
        let (val, rest) = buf.split_at_mut(info.outputs);
        m.value(f, a, val);
        m.jacobian(f, a, &mut rest[..info.jacobian.nnz()]);
        m.value_jacobian(f, a, val, &mut rest[..info.jacobian.nnz()]);
        m.hessian(f, a, &w[..info.outputs], &mut rest[..info.hessian.nnz()]);
    }
}

#[test]
fn evaluation_does_not_allocate() {
    let a = StageArgs {
        x: &[0.1, 0.2, 0.3],
        u: &[0.4, -0.5],
        p: &[0.7, 0.1, 0.2, 0.5],
        s: &[0.9, 1.1, 1.2],
        o: &[2.0, -1.0],
    };
    let mut buf = [0.0; 64];
    let w = [0.5; 64];
    // Sanity check that the counter works at all.
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > before && v.len() == 16);
    let before = allocations();
    for _ in 0..10 {
        evaluate_all(&specs::Everything, &a, &mut buf, &w);
    }
    assert_eq!(allocations() - before, 0);
    assert!(buf.iter().all(|v| v.is_finite()));
}
