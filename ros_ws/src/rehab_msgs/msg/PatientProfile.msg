# Patient profile (pseudonymous).
string patient_id
string name                 # optional
float64 age_years
float64 height_m
float64 mass_kg
float64 thigh_length_m
float64 calf_length_m
string side                 # left, right
uint8 muscle_tone           # Ashworth-like score 0-5 (akdogan2011 Table 1)
