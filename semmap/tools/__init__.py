"""Programs built on the layers below: the kernel compiler (:mod:`semmap.tools.compile_kernels`),
the demo (:mod:`semmap.tools.demo`) and the figures' second process (:mod:`semmap.tools.figures`)."""
