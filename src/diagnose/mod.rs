//! Diagnosis of a model against measured data (in progress).
