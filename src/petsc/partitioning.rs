//! Graph partitioning through PETSc's `MatPartitioning` on a distributed graph (PT-Scotch
//! in Debian's build; `-mat_partitioning_*` options apply).

use super::{check, ffi, read_cstr, Int, Petsc, Result};
use std::ffi::c_void;

/// This rank's rows of a distributed graph in compressed rows: `offsets` (rows + 1
/// entries, from 0) into `neighbours` (global vertex numbers, sorted in each row, no
/// vertex its own neighbour).
pub struct GraphRows<'a> {
    /// Row offsets.
    pub offsets: &'a [Int],
    /// Neighbours, row after row.
    pub neighbours: &'a [Int],
    /// Vertices of the whole graph.
    pub global_vertices: usize,
}

/// Copies `data` into memory from `PetscMalloc`, which `MatCreateMPIAdj` takes over.
fn petsc_copy(data: &[Int]) -> Result<*mut Int> {
    let mut ptr: *mut Int = std::ptr::null_mut();
    let bytes = std::mem::size_of_val(data).max(std::mem::size_of::<Int>());
    // SAFETY: PetscMallocA(1, ...) writes one pointer to `bytes` fresh bytes into `ptr`;
    // the copy stays inside them.
    unsafe {
        check(ffi::PetscMallocA(
            1,
            ffi::PetscBool_PETSC_FALSE,
            line!() as i32,
            c"petsc_copy".as_ptr(),
            c"partitioning.rs".as_ptr(),
            bytes,
            &mut ptr as *mut *mut Int as *mut c_void,
        ))?;
        std::ptr::copy_nonoverlapping(data.as_ptr(), ptr, data.len());
    }
    Ok(ptr)
}

/// Frees an array from [`petsc_copy`] and nulls the pointer.
///
/// # Safety
/// `*ptr` came from `petsc_copy` and nothing else owns it.
unsafe fn petsc_free(ptr: &mut *mut Int) {
    // PetscFreeA takes the address of each pointer, which it sets to null.
    ffi::PetscFreeA(
        1,
        line!() as i32,
        c"petsc_free".as_ptr(),
        c"partitioning.rs".as_ptr(),
        ptr as *mut *mut Int as *mut c_void,
    );
}

/// Destroys the adjacency matrix and the partitioning, also on an early return.
struct Objects {
    adj: ffi::Mat,
    part: ffi::MatPartitioning,
}

impl Drop for Objects {
    fn drop(&mut self) {
        // SAFETY: each is null or a live object this struct owns.
        unsafe {
            if !self.part.is_null() {
                ffi::MatPartitioningDestroy(&mut self.part);
            }
            if !self.adj.is_null() {
                ffi::MatDestroy(&mut self.adj);
            }
        }
    }
}

/// The part (`0..parts`) of each of this rank's vertices from PETSc's partitioner
/// `kind` (e.g. `"ptscotch"`, which `-mat_partitioning_type` overrides), and the name of
/// the partitioner that ran. Collective.
pub fn partition_graph(
    petsc: &Petsc,
    graph: &GraphRows<'_>,
    parts: usize,
    kind: &str,
) -> Result<(Vec<usize>, String)> {
    let rows = graph
        .offsets
        .len()
        .checked_sub(1)
        .expect("offsets has rows + 1 entries");
    assert_eq!(graph.offsets[0], 0, "offsets start at 0");
    assert_eq!(
        graph.offsets[rows] as usize,
        graph.neighbours.len(),
        "offsets end at the neighbour count"
    );
    assert!(
        graph.offsets.windows(2).all(|w| w[0] <= w[1]),
        "offsets grow"
    );
    assert!(
        graph
            .neighbours
            .iter()
            .all(|&v| v >= 0 && (v as usize) < graph.global_vertices),
        "neighbours are vertices of the graph"
    );
    let mut objects = Objects {
        adj: std::ptr::null_mut(),
        part: std::ptr::null_mut(),
    };
    let kind = super::cstring(kind);
    let mut is: ffi::IS = std::ptr::null_mut();
    // SAFETY: the adjacency takes over the two PetscMalloc'ed arrays; every object made
    // here is destroyed by `objects` or below.
    unsafe {
        let mut i = petsc_copy(graph.offsets)?;
        let mut j = match petsc_copy(graph.neighbours) {
            Ok(j) => j,
            Err(e) => {
                petsc_free(&mut i);
                return Err(e);
            }
        };
        let made = check(ffi::MatCreateMPIAdj(
            petsc.comm(),
            rows as Int,
            graph.global_vertices as Int,
            i,
            j,
            std::ptr::null_mut(),
            &mut objects.adj,
        ));
        if made.is_err() && objects.adj.is_null() {
            // Not taken over: still ours to free.
            petsc_free(&mut i);
            petsc_free(&mut j);
        }
        made?;
        check(ffi::MatPartitioningCreate(petsc.comm(), &mut objects.part))?;
        check(ffi::MatPartitioningSetAdjacency(objects.part, objects.adj))?;
        check(ffi::MatPartitioningSetNParts(objects.part, parts as Int))?;
        check(ffi::MatPartitioningSetType(objects.part, kind.as_ptr()))?;
        check(ffi::MatPartitioningSetFromOptions(objects.part))?;
        let mut name: ffi::MatPartitioningType = std::ptr::null();
        check(ffi::MatPartitioningGetType(objects.part, &mut name))?;
        let name = read_cstr(name);
        check(ffi::MatPartitioningApply(objects.part, &mut is))?;
        let result = read_indices(is, rows);
        ffi::ISDestroy(&mut is);
        Ok((result?, name))
    }
}

/// The `rows` entries of a local index set, as parts.
///
/// # Safety
/// `is` is a live index set.
unsafe fn read_indices(is: ffi::IS, rows: usize) -> Result<Vec<usize>> {
    let mut n: Int = 0;
    check(ffi::ISGetLocalSize(is, &mut n))?;
    assert_eq!(n as usize, rows, "one part per local vertex");
    let mut p: *const Int = std::ptr::null();
    check(ffi::ISGetIndices(is, &mut p))?;
    let parts = std::slice::from_raw_parts(p, rows)
        .iter()
        .map(|&v| v as usize)
        .collect();
    check(ffi::ISRestoreIndices(is, &mut p))?;
    Ok(parts)
}
