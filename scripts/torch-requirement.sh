#!/usr/bin/env bash
# Prints the torch requirement every set-up installs before anything else: the CPU build
# that this machine keeps on disk. One place, so setup and lock cannot disagree.
echo "torch==2.13.0"
