// What one rank's failure does to the others: every rank learns of it at the next
// agreement point and stops with the same error, so that no rank waits for ever on
// one that has given up (the MPI job's one rule against hangs).
//
// Every step that can throw (opening the file, building the renderer, a frame's
// rendering, rank 0's writing) runs inside together(), and every rank of the
// communicator calls together() at the same points in the same order; the
// communication between them (lib/mpi/image_compositor.h) runs only after all
// ranks have agreed that the step before it succeeded. A rank that dies outright
// (a signal, SIGKILL) is mpirun's to notice: it ends the job.
#pragma once

#include <mpi.h>

#include <exception>
#include <utility>

namespace octvol::mpi {

// Called by every rank of `comm` at the same point, with what this rank's step threw
// (null: nothing). Returns when no rank failed. Otherwise throws on every rank: a
// rank that failed rethrows its own exception; the others throw an error of the
// same kind (UsageError, InputError, FormatError, IoError, Error) carrying the message
// of the lowest failing rank, as "rank R of N: <message>".
void agreeOnFailure(MPI_Comm comm, const std::exception_ptr& failure);

// True once agreeOnFailure() has thrown on this rank: the exception in flight is one
// every rank throws. Any other exception reached only this rank, whose peers may be
// waiting for it in MPI: the caller must then end the job (MPI_Abort).
bool failureAgreed();

// Runs `step` on this rank, then agreeOnFailure() with what it threw.
template <class Step>
void together(MPI_Comm comm, Step&& step) {
  std::exception_ptr failure;
  try {
    std::forward<Step>(step)();
  } catch (...) {
    failure = std::current_exception();
  }
  agreeOnFailure(comm, failure);
}

}  // namespace octvol::mpi
