# Arachnid quadruped analogous to Magnecko (report): 4.5 kg base, 0.2 kg/m aluminium links,
# Maxon DT50M at every joint, 13.5 kg in total. Schema and per-field docs:
# lunarexp/config/schema.py (RobotConfig). DT50M figures are estimates (no datasheet in the
# report): motor 0.7 kg (the mass that closes the 13.5 kg total), rotor 1e-5 kg m^2 x 18^2
# reflected, 10 Nm peak.
name: magnecko_like
