// sylva-dataset: the dataset writers of a rendered shot (see writers.h).
#include <malloc.h>

#include "pipeline/core/cli.h"
#include "stages/dataset/writers.h"

int main(int argc, char** argv) {
  // Every frame allocates and frees some 40 MB of image buffers; keeping freed memory in the
  // heap instead of unmapping it saves their page faults (a tenth of the run, measured).
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  sylva::cli::Common common;
  sylva::dataset_writers::RunOptions opt;
  CLI::App app{"Writes a rendered shot as COLMAP, nerfstudio, masks, COCO and optical flow",
               "sylva-dataset"};
  sylva::cli::add_common(app, common);
  {
    sylva::DatasetParams defaults;
    app.footer("\nParameters (recipe section `dataset`, or --set dataset.KEY=VALUE):\n" +
               sylva::params::help_table(sylva::params::describe(defaults, "dataset")));
  }
  app.add_option("--recipe", opt.recipe, "recipe or recipe.lock.yaml (default: built-in defaults)");
  app.add_option("--plants", opt.plants, "the dataset's ecosystem/plants.csv (masks, coco)");
  app.add_option("--frames", opt.frames,
                 "frames: 7, 1-100, 1-100:5 or lists such as 1-10,20 (default: render.frames)");
  return sylva::cli::run(app, argc, argv, common, [&] {
    opt.out = common.out;
    opt.sets = common.sets;
    sylva::dataset_writers::run(opt);
  });
}
