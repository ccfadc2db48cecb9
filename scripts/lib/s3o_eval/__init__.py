"""The project's own evaluator: reads bundles and DAVIS-layout data with numpy and json only.

It is the judge of the pipeline, so it depends on nothing the pipeline builds (no native
module): numpy for arrays, cv2 only for reading images, drawing pictures and counting the
pieces of a mask.

Modules:
  errors    InputError, the one exception a user's bad input raises
  io        bundle (../shared/BUNDLE.md) and data-folder readers
  raster    vectorised z-buffer rasteriser (numpy only; also used inside Blender)
  surface   even surface sampling, nearest neighbours, point-to-triangle distances
  metrics   PCK-T, silhouette IoU and the pieces of a true mask, Chamfer / F-score after
            similarity alignment, skeleton
  pictures  overlays a person looks at
  synthetic crude bundles fitted to masks, and tiny scenes with known answers (tests, bench)
  cli       `scripts/evaluate`
"""
