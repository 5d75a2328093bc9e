package jointlimits

import (
	"context"
	"errors"
	"fmt"
	"io"
	"sync"

	"google.golang.org/grpc"
	"google.golang.org/grpc/codes"

	pb "github.com/jointlimits/jointlimits/client/go/jointlimitsv1"
)

// Stream is one bidirectional Stream call: batches pipelined with a bounded
// window, results handed back in the order the batches were sent.
//
// At most window batches are unanswered on the wire: Send blocks until the
// server has answered enough of them. A goroutine owned by the Stream takes
// every result off the wire as it arrives (so a slow consumer never stalls
// the server) and queues it for Recv; Send never waits for Recv, so one
// goroutine may Send everything and then Recv everything. Use at most one
// sending and one receiving goroutine.
type Stream struct {
	call   grpc.BidiStreamingClient[pb.FrameBatch, pb.FrameResult]
	ctx    context.Context // the call's: Close tells an abandoned call by it
	cancel context.CancelFunc
	window int

	nextSeq uint64 // sender only

	mu         sync.Mutex
	sendClosed bool
	cond       *sync.Cond
	unanswered []uint64          // seqs sent, results not yet read
	ready      []*pb.FrameResult // read, not yet returned by Recv
	done       bool              // the reader saw the end of the call
	err        error             // why the call ended (nil: cleanly)
}

// OpenStream starts a Stream call with at most window batches in flight
// (window < 1 is an error). Cancelling ctx ends the call.
func (c *Client) OpenStream(ctx context.Context, window int) (*Stream, error) {
	if window < 1 {
		return nil, &Error{Op: "Stream", Code: codes.InvalidArgument, Message: "window must be at least 1"}
	}
	ctx, cancel := context.WithCancel(ctx)
	call, err := c.constraints.Stream(ctx)
	if err != nil {
		cancel()
		return nil, wrap("Stream", err)
	}
	s := &Stream{call: call, ctx: ctx, cancel: cancel, window: window, nextSeq: 1}
	s.cond = sync.NewCond(&s.mu)
	go s.readLoop()
	return s, nil
}

func (s *Stream) readLoop() {
	for {
		r, err := s.call.Recv()
		s.mu.Lock()
		if err != nil {
			s.done = true
			switch {
			case errors.Is(err, io.EOF):
				if len(s.unanswered) > 0 {
					s.err = &Error{Op: "Stream", Code: codes.Internal,
						Message: fmt.Sprintf("the server ended the stream with %d batches unanswered (first seq %d)",
							len(s.unanswered), s.unanswered[0])}
				}
			default:
				if s.err == nil {
					s.err = wrap("Stream", err)
				}
			}
			s.cond.Broadcast()
			s.mu.Unlock()
			return
		}
		if s.err == nil {
			switch {
			case len(s.unanswered) == 0:
				s.err = &Error{Op: "Stream", Code: codes.Internal,
					Message: fmt.Sprintf("result for seq %d with no batch outstanding", r.GetSeq())}
				s.cancel()
			case r.GetSeq() != s.unanswered[0]:
				s.err = &Error{Op: "Stream", Code: codes.Internal,
					Message: fmt.Sprintf("results out of order: got seq %d, expected %d", r.GetSeq(), s.unanswered[0])}
				s.cancel()
			default:
				s.unanswered = s.unanswered[1:]
				s.ready = append(s.ready, r)
			}
		}
		s.cond.Broadcast()
		s.mu.Unlock()
	}
}

// Send sends one batch and returns its seq: the batch's own when nonzero,
// otherwise the stream's next (1, 2, ...; the batch is modified). It blocks
// while window batches are unanswered, and fails once the call has ended or
// after CloseSend.
func (s *Stream) Send(batch *pb.FrameBatch) (uint64, error) {
	s.mu.Lock()
	if s.sendClosed {
		s.mu.Unlock()
		return 0, &Error{Op: "Stream", Code: codes.FailedPrecondition, Message: "Send after CloseSend"}
	}
	if batch.GetSeq() == 0 {
		batch.Seq = s.nextSeq
	}
	for len(s.unanswered) >= s.window && !s.done && s.err == nil {
		s.cond.Wait()
	}
	if s.err != nil || s.done {
		err := s.err
		s.mu.Unlock()
		if err == nil {
			err = &Error{Op: "Stream", Code: codes.Unavailable, Message: "the server ended the stream"}
		}
		return 0, err
	}
	// Registered before the write: the answer may be read before Send returns.
	s.unanswered = append(s.unanswered, batch.GetSeq())
	s.mu.Unlock()
	s.nextSeq = batch.GetSeq() + 1
	if err := s.call.Send(batch); err != nil {
		// io.EOF: the call has ended; the reader has (or will have) its status.
		s.mu.Lock()
		s.sendClosed = true
		if n := len(s.unanswered); n > 0 && s.unanswered[n-1] == batch.GetSeq() {
			s.unanswered = s.unanswered[:n-1]
		}
		for !s.done {
			s.cond.Wait()
		}
		ended := s.err
		s.mu.Unlock()
		if ended == nil {
			ended = wrap("Stream", err)
		}
		return 0, ended
	}
	return batch.GetSeq(), nil
}

// Recv returns the result of the oldest batch not yet returned, blocking
// until it arrives. A batch the server rejected comes back as a result with
// Error set (see BatchError), not as an error of Recv: the stream goes on.
// After CloseSend, once every result has been returned, Recv returns io.EOF;
// it returns the call's error when the call failed.
func (s *Stream) Recv() (*pb.FrameResult, error) {
	s.mu.Lock()
	defer s.mu.Unlock()
	for len(s.ready) == 0 && !s.done && s.err == nil {
		if len(s.unanswered) == 0 && !s.sendClosed {
			return nil, &Error{Op: "Stream", Code: codes.FailedPrecondition, Message: "no batch outstanding"}
		}
		s.cond.Wait()
	}
	if s.err != nil && (len(s.ready) == 0 || Code(s.err) == codes.Internal) {
		return nil, s.err
	}
	if len(s.ready) == 0 {
		return nil, io.EOF
	}
	r := s.ready[0]
	s.ready[0] = nil
	s.ready = s.ready[1:]
	return r, nil
}

// Pending is the number of batches sent whose result Recv has not returned.
func (s *Stream) Pending() int {
	s.mu.Lock()
	defer s.mu.Unlock()
	return len(s.unanswered) + len(s.ready)
}

// CloseSend half-closes the stream: no more Send; Recv returns what is
// pending, then io.EOF.
func (s *Stream) CloseSend() error {
	s.mu.Lock()
	if s.sendClosed {
		s.mu.Unlock()
		return nil
	}
	s.sendClosed = true
	s.cond.Broadcast()
	s.mu.Unlock()
	// Only the sending goroutine calls CloseSend, so it never races a Send.
	return wrap("Stream", s.call.CloseSend())
}

// Close half-closes, waits for the server to end the call (dropping results
// not taken with Recv) and returns the call's error, if any. Close after an
// abandoned call: cancel the context passed to OpenStream first.
func (s *Stream) Close() error {
	// A cancelled context has ended the call already. A half-close sent now
	// could reach the server before the cancellation does, and the server
	// would then end the call cleanly: the caller's cancellation would be
	// lost. So an abandoned call is not half-closed, and its Close reports
	// the context's error whatever the reader saw.
	abandoned := s.ctx.Err()
	if abandoned == nil {
		_ = s.CloseSend()
	}
	s.mu.Lock()
	for !s.done {
		s.cond.Wait()
	}
	err := s.err
	if err == nil && abandoned != nil {
		err = wrap("Stream", abandoned)
	}
	s.ready = nil
	s.mu.Unlock()
	s.cancel()
	return err
}

// EvaluateStream streams every batch with at most window in flight and calls
// fn for each result, in order (a rejected batch's result has Error set).
// It stops at the first error of the call or of fn, and returns it.
func (c *Client) EvaluateStream(ctx context.Context, batches []*pb.FrameBatch, window int, fn func(*pb.FrameResult) error) error {
	ctx, cancel := context.WithCancel(ctx)
	defer cancel()
	s, err := c.OpenStream(ctx, window)
	if err != nil {
		return err
	}
	take := func() error {
		r, err := s.Recv()
		if err != nil {
			return err
		}
		return fn(r)
	}
	for _, b := range batches {
		for s.Pending() >= window {
			if err := take(); err != nil {
				return err
			}
		}
		if _, err := s.Send(b); err != nil {
			return err
		}
	}
	if err := s.CloseSend(); err != nil {
		return err
	}
	for s.Pending() > 0 {
		if err := take(); err != nil {
			return err
		}
	}
	return s.Close()
}
