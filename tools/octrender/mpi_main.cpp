// octrender-mpi: octrender's render command over the ranks of an MPI job
// (sort-last parallel raycasting, lib/mpi/mpi_render_job.h). Every rank parses the
// same command line; rank 0 prints and writes, the others stay silent.
#include <mpi.h>

#include <CLI/CLI.hpp>

#include "common/tool_main.h"
#include "lib/mpi/mpi_render_job.h"
#include "lib/mpi/rank_failure.h"
#include "octrender/render_command.h"

int main(int argc, char** argv) {
  using namespace octvol;
  using namespace octvol::tools;
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);  // only this thread calls MPI
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  CLI::App app(
      "octrender-mpi: render a .octv file across the processes of an MPI job. Each rank draws\n"
      "one part of the octree's blocks (a k-d tree of brick boxes balanced by the blocks'\n"
      "cost) from its own brick cache; the partial images are composited in the view's\n"
      "front-to-back order of the parts and rank 0 writes the image, within 1/255 of\n"
      "`octrender render` with the same flags.",
      "octrender-mpi");
  app.footer(std::string(R"(Examples:
  mpirun -np 4 octrender-mpi render ch2.octv -o ch2.png --preset surface --stats
  mpirun -np 3 octrender-mpi render big.octv -o turn.png --frames 36 --composite binary-swap
  mpirun -np 8 octrender-mpi render ct.octv -o mip.exr --mip --stats-json ranks.json

Every flag of `octrender render` applies, except --method tm/tm-brute (texture
mapping renders on one process) and --ray-spacing other than 1.
With --stats, rank 0 prints each rank's blocks, bricks loaded, render and composite
time and bytes sent, and the imbalance (max/mean); --stats-json records them under
"ranks", "composite", "imbalance" and "per_rank". --memory is each rank's budget;
without it the ranks on one machine share its default (a quarter of its memory).
)") + kExitCodeHelp);
  app.require_subcommand(1);
  RenderArgs render;
  CLI::App* cmd = addRenderCommand(app, render);
  std::string composite = "auto";
  cmd->add_option("--composite", composite,
                  "how partial images are composited: direct-send (each rank sends the pieces\n"
                  "it covers to the owner of each band of rows), binary-swap (log2 N rounds of\n"
                  "half-image exchanges), or auto (direct-send up to 64 ranks)")
      ->capture_default_str();
  int code = 0;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // Every rank parsed the same line: only rank 0 says what was wrong.
    code = rank == 0 ? commandLineRefused("octrender-mpi", app, e)
                     : (e.get_exit_code() == 0 ? 0 : int(kExitUsage));
    MPI_Finalize();
    return code;
  }
  code = runTool(
      "octrender-mpi",
      [&] {
        // The flags' checks, agreed: every rank refuses the same line alike.
        mpi::CompositeSchedule schedule = mpi::CompositeSchedule::kAuto;
        mpi::together(MPI_COMM_WORLD, [&] {
          (void)optionsFromArgs(render);
          schedule = mpi::scheduleNamed(composite);
        });
        try {
          return runWithConsole(render, rank == 0,
                                [&](const RenderOptions& o, const RenderConsole& console) {
                                  mpi::renderFramesMpi(o, schedule, MPI_COMM_WORLD, console);
                                });
        } catch (...) {
          if (mpi::failureAgreed()) throw;  // every rank stops with it
          // This rank alone failed (outside an agreement point, e.g. out of memory
          // while compositing): its peers may wait for it in MPI, so it says why and
          // ends the whole job.
          const std::exception_ptr e = std::current_exception();
          const std::string who = "octrender-mpi (rank " + std::to_string(rank) + ")";
          MPI_Abort(MPI_COMM_WORLD,
                    runTool(who.c_str(), [&]() -> int { std::rethrow_exception(e); }));
          return int(kExitInternal);
        }
      },
      rank == 0);
  MPI_Finalize();
  return code;
}
