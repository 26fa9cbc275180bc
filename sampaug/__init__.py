"""SAMP augmentation: sitting sub-sequences, captions, chairs fitted by contact and penetration."""
