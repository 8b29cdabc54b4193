//! Point clouds in: the readers are `io`'s, beside its writers (one module per format).

pub use io::read::{read_cloud, Cloud, CloudError};
