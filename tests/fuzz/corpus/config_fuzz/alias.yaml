a: &x {b: 1}
source: *x
