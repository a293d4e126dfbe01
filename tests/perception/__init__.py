"""Tests of amrdock.perception (real OpenCV, real MuJoCo renders, real photos)."""
