"""Benchmark samples: observed + future windows with their targets and neighbours (stage ``windows``)."""
