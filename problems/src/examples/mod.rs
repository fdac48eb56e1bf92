//! Controllers outside the paper, driven in closed loop by `problems/examples/`: their specs
//! live here so that the examples, the export command and the tests reach the same models.

pub mod bicycle;
pub mod cart_pole;
pub mod point_mass_3d;
