# Flat plane; the terrain curriculum has nothing to raise.
name: flat
kind: flat
