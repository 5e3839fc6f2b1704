//! Rigid-body algorithms generic over the scalar type.
